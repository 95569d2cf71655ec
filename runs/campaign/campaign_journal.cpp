#include "campaign_journal.h"

#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace demcal {

namespace {
const char* kMagic = "# demcal campaign journal v1";

std::string Number(double v) {
  if (std::isnan(v)) return "nan";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

std::string Clean(std::string s) {
  for (char& c : s)
    if (c == ',' || c == '\n' || c == '\r') c = ';';
  return s;
}

std::vector<std::string> Split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}
}  // namespace

std::string CampaignHash(const CampaignSpec& spec) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : spec.text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char buf[20];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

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
  if (with_wall_time) r += "," + Number(out.wall_time_s);
  for (double v : in.values) r += "," + Number(v);
  for (double v : out.outputs) r += "," + Number(v);
  return r + "," + Clean(out.error);
}

CampaignJournal::CampaignJournal(const std::string& path, const CampaignSpec& spec, bool resume)
    : path_(path) {
  const std::string hash_line = "# campaign_hash: " + CampaignHash(spec);
  const std::string header = Header(spec, true);
  const std::vector<RunInput> runs = ExpandCampaign(spec);
  const bool exists = std::filesystem::exists(path);
  if (exists && !resume)
    throw std::invalid_argument("a journal already exists at " + path +
                                "; pass --resume to continue it, or choose another --out");
  if (exists) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    // Only complete lines count: a run killed while writing leaves a torn one.
    const size_t complete = text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1;
    std::stringstream lines(text.substr(0, complete));
    std::string line;
    int n = 0;
    while (std::getline(lines, line)) {
      ++n;
      if (n == 1 && line != kMagic)
        throw std::invalid_argument(path + " is not a demcal campaign journal");
      if (n == 2 && line != hash_line)
        throw std::invalid_argument(path + " was written by a different campaign configuration (" +
                                    line.substr(line.find(':') + 1) + " vs " + CampaignHash(spec) +
                                    "); resume with the same file, or choose another --out");
      if (n == 3 && line != header)
        throw std::invalid_argument(path + ": unexpected journal columns");
      if (n <= 3) continue;
      const auto c = Split(line);
      const size_t np = spec.parameters.size(), no = spec.outputs.size();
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
    if (complete < text.size()) std::filesystem::resize_file(path, complete);
    if (n < 3) std::filesystem::remove(path);  // header never completed: start again
  }
  const bool fresh = !std::filesystem::exists(path);
  file_ = std::fopen(path.c_str(), "a");
  if (!file_) throw std::runtime_error("cannot open the campaign journal " + path);
  if (fresh) {
    std::fprintf(file_, "%s\n%s\n%s\n", kMagic, hash_line.c_str(), header.c_str());
    std::fflush(file_);
    ::fsync(::fileno(file_));
  }
}

CampaignJournal::~CampaignJournal() {
  if (file_) std::fclose(file_);
}

void CampaignJournal::Append(const RunInput& in, const RunOutcome& out) {
  const std::string line = FormatRow(in, out, true) + "\n";
  if (std::fwrite(line.data(), 1, line.size(), file_) != line.size() || std::fflush(file_) != 0)
    throw std::runtime_error("cannot write to the campaign journal " + path_);
  ::fsync(::fileno(file_));
  rows_[in.index] = {in, out};
}

}  // namespace demcal
