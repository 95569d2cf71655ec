// Reading lab files: one or more paths (merged into one LabData), or the
// embedded seed data when there are none.
#pragma once
#include <cstdio>
#include <string>
#include <vector>

#include "objectives/lab_import.h"

namespace demcal {

std::string ReadTextFile(const std::string& path, const std::string& what);

// What a subcommand's --lab, --sigma3, --layers, --columns, --q-tolerance and
// --q-offset say.
struct LabFiles {
  std::vector<std::string> paths;  // empty = the embedded seed curves
  // For files without the column: one value for every file, or one per file.
  std::vector<double> sigma3_kpa;
  std::vector<int> layers;
  LabImportOptions import;  // the rest; its sigma3/layers are set per file

  bool IsValid(std::string* error) const;
};

LabData LoadLabData(const LabFiles& files);
LabData LoadLabData(const std::string& path);  // "" = embedded seed curves
// What identifies the recordings in a journal: the files' bytes and the
// import options (one file read with the default options: its bytes alone,
// as before these options existed).
std::string LabDataIdentity(const LabFiles& files);
TensileTarget LoadTensileTarget(const std::string& path);  // "" = embedded PET50-50

// A report's Markdown section on what the import changed (nothing when it
// changed nothing).
void WriteLabImportNotes(const LabData& lab, std::FILE* f);

}  // namespace demcal
