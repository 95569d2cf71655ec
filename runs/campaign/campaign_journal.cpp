#include "campaign_journal.h"

#include <cstdlib>

#include "runs/executor/append_journal.h"

namespace demcal {

namespace {
const char* kMagic = "# demcal campaign journal v1";
}  // namespace

std::string CampaignHash(const CampaignSpec& spec) { return TextHash(spec.text); }

std::string CampaignJournal::Header(const CampaignSpec& spec, bool with_wall_time) {
  std::string h = "index,seed,status";
  if (with_wall_time) h += ",wall_time_s";
  for (const auto& p : spec.parameters) h += "," + p.name;
  for (const auto& o : spec.outputs) h += "," + o;
  return h + ",error";
}

std::string CampaignJournal::FormatRow(const RunInput& in, const RunOutcome& out,
                                       bool with_wall_time) {
  std::string r =
      std::to_string(in.index) + "," + std::to_string(in.seed) + "," + (out.ok ? "ok" : "failed");
  if (with_wall_time) r += "," + ExactNumber(out.wall_time_s);
  for (double v : in.values) r += "," + ExactNumber(v);
  for (double v : out.outputs) r += "," + ExactNumber(v);
  return r + "," + CellText(out.error);
}

CampaignJournal::CampaignJournal(const std::string& path, const CampaignSpec& spec, bool resume)
    : file_(std::make_unique<AppendJournal>(path, kMagic, CampaignHash(spec), Header(spec, true),
                                            resume, "campaign")) {
  const std::vector<RunInput> runs = ExpandCampaign(spec);
  const size_t np = spec.parameters.size(), no = spec.outputs.size();
  for (const std::string& line : file_->existing_lines()) {
    const auto c = SplitCells(line);
    if (c.size() != 5 + np + no) continue;  // unreadable line: the run is redone
    JournalRow row;
    row.input = runs.at(std::stoul(c[0]));
    row.outcome.ok = c[2] == "ok";
    row.outcome.wall_time_s = std::strtod(c[3].c_str(), nullptr);
    for (size_t k = 0; k < no; ++k)
      row.outcome.outputs.push_back(std::strtod(c[4 + np + k].c_str(), nullptr));
    row.outcome.error = c.back();
    rows_[row.input.index] = row;
  }
}

CampaignJournal::~CampaignJournal() = default;

void CampaignJournal::Append(const RunInput& in, const RunOutcome& out) {
  file_->Append(FormatRow(in, out, true));
  rows_[in.index] = {in, out};
}

}  // namespace demcal
