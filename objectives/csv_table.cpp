#include "csv_table.h"

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace demcal {

void FailAt(const std::string& source, int line, const std::string& what) {
  std::ostringstream s;
  s << source << ":" << line << ": " << what;
  throw std::invalid_argument(s.str());
}

namespace {
std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

// Cells of one line; a cell in double quotes may hold the delimiter, and ""
// inside it is one quote.
std::vector<std::string> SplitCells(const std::string& line, char delimiter) {
  std::vector<std::string> out;
  std::string cell;
  bool quoted = false, was_quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cell += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cell += c;
      }
    } else if (c == '"' && Trim(cell).empty()) {
      quoted = was_quoted = true;
      cell.clear();
    } else if (c == delimiter) {
      out.push_back(was_quoted ? cell : Trim(cell));
      cell.clear();
      was_quoted = false;
    } else {
      cell += c;
    }
  }
  out.push_back(was_quoted ? cell : Trim(cell));
  return out;
}

char DetectDelimiter(const std::string& header) {
  size_t count[3] = {0, 0, 0};
  const char cand[3] = {',', ';', '\t'};
  bool quoted = false;
  for (char c : header) {
    if (c == '"') quoted = !quoted;
    if (quoted) continue;
    for (int k = 0; k < 3; ++k) count[k] += c == cand[k];
  }
  int best = 0;
  for (int k = 1; k < 3; ++k)
    if (count[k] > count[best]) best = k;
  return cand[best];
}
}  // namespace

bool ParseNumberCell(const std::string& cell, double* value) {
  if (cell.empty()) return false;
  const char* b = cell.c_str();
  char* e = nullptr;
  const double v = std::strtod(b, &e);
  if (e == b || *e != '\0' || !std::isfinite(v)) return false;
  *value = v;
  return true;
}

CsvTable ReadCsvTable(const std::string& text_in, const std::string& source) {
  CsvTable t;
  std::string text = text_in;
  if (text.compare(0, 3, "\xEF\xBB\xBF") == 0) {
    t.bom = true;
    text.erase(0, 3);
  }
  t.crlf = text.find("\r\n") != std::string::npos;
  std::stringstream in(text);
  std::string raw;
  int n = 0;
  while (std::getline(in, raw)) {
    ++n;
    const std::string s = Trim(raw);
    if (s.empty()) continue;
    if (s[0] == '#') {
      const size_t colon = s.find(':');
      if (colon != std::string::npos) {
        // Repeated keys (a multi-line rule) are joined line by line.
        std::string& v = t.meta[Trim(s.substr(1, colon - 1))];
        v += (v.empty() ? "" : "\n") + Trim(s.substr(colon + 1));
      }
      continue;
    }
    if (t.header.empty()) {
      t.delimiter = DetectDelimiter(s);
      t.header = SplitCells(s, t.delimiter);
      t.header_line = n;
      continue;
    }
    std::vector<std::string> cells = SplitCells(s, t.delimiter);
    // A line of separators only (a spreadsheet's empty row) is no row.
    bool empty = true;
    for (const auto& c : cells) empty = empty && c.empty();
    if (empty) continue;
    t.rows.push_back(std::move(cells));
    t.lines.push_back(n);
  }
  if (t.header.empty()) FailAt(source, n, "no header line; the file is empty");
  return t;
}

}  // namespace demcal
