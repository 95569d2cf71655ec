// The campaign journal: an AppendJournal (append-only, fsync'ed per line)
// with one line per finished run keyed by its design index, so a campaign
// killed at any moment resumes without losing or repeating a finished run.
// Its hash line is that of the campaign file.
#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "runs/campaign/campaign_run.h"

namespace demcal {

class AppendJournal;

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
  std::unique_ptr<AppendJournal> file_;
  std::map<size_t, JournalRow> rows_;
};

std::string CampaignHash(const CampaignSpec& spec);

}  // namespace demcal
