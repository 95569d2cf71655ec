// The campaign journal: an append-only CSV, one line per finished run,
// flushed and fsync'ed at once, so a campaign killed at any moment resumes
// without losing or repeating a finished run. Its second line carries a hash
// of the campaign file: a journal of another configuration is refused.
#pragma once
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "runs/campaign/campaign_run.h"

namespace demcal {

struct JournalRow {
  RunInput input;
  RunOutcome outcome;
};

class CampaignJournal {
 public:
  // Opens (creating when absent) DIR/journal.csv for `spec`. With
  // resume = false an existing journal is an error.
  CampaignJournal(const std::string& path, const CampaignSpec& spec, bool resume);
  ~CampaignJournal();
  CampaignJournal(const CampaignJournal&) = delete;
  CampaignJournal& operator=(const CampaignJournal&) = delete;

  const std::map<size_t, JournalRow>& rows() const { return rows_; }
  void Append(const RunInput& in, const RunOutcome& out);

  // One CSV line for a run (also the results table format).
  static std::string FormatRow(const RunInput& in, const RunOutcome& out, bool with_wall_time);
  static std::string Header(const CampaignSpec& spec, bool with_wall_time);

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  std::map<size_t, JournalRow> rows_;
};

std::string CampaignHash(const CampaignSpec& spec);

}  // namespace demcal
