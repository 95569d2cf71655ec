// The journal file under campaigns and calibrations: an append-only text file
// (magic line, configuration-hash line, column header, then one line per
// finished run), each line flushed and fsync'ed as it is written, so a job
// killed at any moment loses no finished run. A torn last line is dropped on
// reopening; a journal of another configuration is refused.
#pragma once
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "objectives/number_text.h"

namespace demcal {

// A journal whose runs a kernel with other results made (its first line
// names another kPhysicsVersion, kernel/physics_version.h).
class StaleJournalError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

class AppendJournal {
 public:
  // Opens `path` (creating it when absent). With resume = false an existing
  // journal is an error; with resume = true its magic, hash and header must
  // match. `what` names the job in messages ("campaign", "calibration").
  // The first line is `magic` and this build's PhysicsVersionTag(): a
  // journal of another physics version is refused (StaleJournalError).
  // `also_accepted`: hashes an existing journal may carry instead of `hash`
  // (the same configuration's identity as an older demcal wrote it).
  AppendJournal(const std::string& path, const std::string& magic, const std::string& hash,
                const std::string& header, bool resume, const std::string& what,
                const std::vector<std::string>& also_accepted = {});
  ~AppendJournal();
  AppendJournal(const AppendJournal&) = delete;
  AppendJournal& operator=(const AppendJournal&) = delete;

  // The complete data lines found when it was opened.
  const std::vector<std::string>& existing_lines() const { return lines_; }
  void Append(const std::string& line);  // one line, without '\n'
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  std::vector<std::string> lines_;
};

// The complete lines of a journal file (a torn last line is left out), with
// the bytes they fill and the file's size.
std::vector<std::string> CompleteJournalLines(const std::string& path, size_t* complete_bytes,
                                              size_t* file_bytes);
// Read-only, for reusing another job's runs: the data lines of a journal,
// its magic and column header checked but not its configuration hash.
std::vector<std::string> ReadJournalRuns(const std::string& path, const std::string& magic,
                                         const std::string& header, const std::string& what);

// FNV-1a hash of a text, as 16 hex digits.
std::string TextHash(const std::string& text);
// CSV cells of a journal line (no quoting: journal cells hold no commas).
std::vector<std::string> SplitCells(const std::string& line);
// Commas and line breaks replaced, so the text fits one cell.
std::string CellText(std::string s);

}  // namespace demcal
