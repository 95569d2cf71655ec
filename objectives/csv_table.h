// The text layer of demcal's CSV readers: '#' metadata lines, a header, data
// rows, whatever the exporting program did to them (UTF-8 byte-order mark,
// CRLF line endings, ',', ';' or tab separators, double-quoted cells).
#pragma once
#include <map>
#include <string>
#include <vector>

namespace demcal {

struct CsvTable {
  std::map<std::string, std::string> meta;  // '# key: value' (repeats joined by '\n')
  std::vector<std::string> header;          // trimmed, quotes removed
  std::vector<std::vector<std::string>> rows;
  std::vector<int> lines;  // 1-based file line of each row
  int header_line = 0;
  char delimiter = ',';
  bool crlf = false;  // Windows line endings
  bool bom = false;   // a UTF-8 byte-order mark (Excel's "CSV UTF-8")
};

// Throws std::invalid_argument("SOURCE:LINE: what") for a file without a
// header. The delimiter is the one of ',', ';', tab that the header uses
// most (outside quotes).
CsvTable ReadCsvTable(const std::string& text, const std::string& source);

[[noreturn]] void FailAt(const std::string& source, int line, const std::string& what);

// strtod of the whole cell; false for an empty or partly numeric cell, and
// for inf/nan.
bool ParseNumberCell(const std::string& cell, double* value);

}  // namespace demcal
