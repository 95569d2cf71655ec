#include "append_journal.h"

#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "kernel/physics_version.h"

namespace demcal {

std::string TextHash(const std::string& text) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char buf[20];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::vector<std::string> SplitCells(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

std::string CellText(std::string s) {
  for (char& c : s)
    if (c == ',' || c == '\n' || c == '\r') c = ';';
  return s;
}

std::vector<std::string> CompleteJournalLines(const std::string& path, size_t* complete_bytes,
                                              size_t* file_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("cannot read the journal " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  // Only complete lines count: a job killed while writing leaves a torn one.
  const size_t nl = text.rfind('\n');
  const size_t complete = nl == std::string::npos ? 0 : nl + 1;
  std::stringstream lines(text.substr(0, complete));
  std::vector<std::string> out;
  std::string line;
  while (std::getline(lines, line)) out.push_back(line);
  if (complete_bytes) *complete_bytes = complete;
  if (file_bytes) *file_bytes = text.size();
  return out;
}

namespace {
// The first line of a journal of kind `magic` written by this build.
std::string FullMagic(const std::string& magic) { return magic + PhysicsVersionTag(); }

// Throws, naming the file and what to do, unless `line` is this build's
// magic line of kind `magic`: a journal of another kind, or of this kind
// from a kernel whose results differ (StaleJournalError).
void CheckMagic(const std::string& path, const std::string& line, const std::string& magic,
                const std::string& what) {
  if (line == FullMagic(magic)) return;
  if (line.rfind(magic, 0) != 0)
    throw std::invalid_argument(path + " is not a demcal " + what + " journal");
  int version = 1;
  const size_t at = line.find(" physics=", magic.size());
  if (at != std::string::npos) version = std::atoi(line.c_str() + at + 9);
  throw StaleJournalError(path + " holds the runs of demcal's physics version " +
                          std::to_string(version) + "; this build computes version " +
                          std::to_string(kPhysicsVersion) +
                          ", whose results differ (the kernel changed), so none of them can "
                          "be served: choose another --out, or remove the journal to run "
                          "everything again");
}
}  // namespace

std::vector<std::string> ReadJournalRuns(const std::string& path, const std::string& magic,
                                         const std::string& header, const std::string& what) {
  std::vector<std::string> all = CompleteJournalLines(path, nullptr, nullptr);
  if (all.empty()) throw std::invalid_argument(path + " is not a demcal " + what + " journal");
  CheckMagic(path, all[0], magic, what);
  if (all.size() < 3) return {};
  if (all[2] != header)
    throw std::invalid_argument(path +
                                ": unexpected journal columns (written by another demcal "
                                "version?); its runs cannot be reused");
  return {all.begin() + 3, all.end()};
}

AppendJournal::AppendJournal(const std::string& path, const std::string& magic,
                             const std::string& hash, const std::string& header, bool resume,
                             const std::string& what, const std::vector<std::string>& also_accepted)
    : path_(path) {
  const std::string hash_line = "# " + what + "_hash: " + hash;
  auto accepted = [&](const std::string& line) {
    if (line == hash_line) return true;
    for (const std::string& h : also_accepted)
      if (line == "# " + what + "_hash: " + h) return true;
    return false;
  };
  if (std::filesystem::exists(path)) {
    if (!resume)
      throw std::invalid_argument("a journal already exists at " + path +
                                  "; pass --resume to continue it, or choose another --out");
    size_t complete = 0, size = 0;
    const std::vector<std::string> all = CompleteJournalLines(path, &complete, &size);
    int n = 0;
    for (const std::string& line : all) {
      ++n;
      if (n == 1) CheckMagic(path, line, magic, what);
      if (n == 2 && !accepted(line))
        throw std::invalid_argument(path + " was written by a different " + what +
                                    " configuration (" + line.substr(line.find(':') + 2) + " vs " +
                                    hash + "); resume with the same " +
                                    "configuration and data, or choose another --out");
      if (n == 3 && line != header)
        throw std::invalid_argument(path +
                                    ": unexpected journal columns (written by another "
                                    "demcal version?); choose another --out");
      if (n > 3) lines_.push_back(line);
    }
    if (complete < size) std::filesystem::resize_file(path, complete);
    if (n < 3) std::filesystem::remove(path);  // header never completed: start again
  }
  const bool fresh = !std::filesystem::exists(path);
  file_ = std::fopen(path.c_str(), "a");
  if (!file_) throw std::runtime_error("cannot open the " + what + " journal " + path);
  if (fresh) {
    std::fprintf(file_, "%s\n%s\n%s\n", FullMagic(magic).c_str(), hash_line.c_str(),
                 header.c_str());
    std::fflush(file_);
    ::fsync(::fileno(file_));
  }
}

AppendJournal::~AppendJournal() {
  if (file_) std::fclose(file_);
}

void AppendJournal::Append(const std::string& text) {
  const std::string line = text + "\n";
  if (std::fwrite(line.data(), 1, line.size(), file_) != line.size() || std::fflush(file_) != 0)
    throw std::runtime_error("cannot write to the journal " + path_ + " (disk full?)");
  ::fsync(::fileno(file_));
}

}  // namespace demcal
