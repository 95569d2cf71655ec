#include "lab_import.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numeric>
#include <set>
#include <stdexcept>

#include "objectives/csv_table.h"

namespace demcal {

namespace {

enum class Quantity { kStress, kStrain, kCount };

struct Target {
  const char* name;   // demcal's column
  const char* alias;  // the same without its unit
  Quantity quantity;
};
constexpr int kSigma3 = 0, kLayers = 1, kAxial = 2, kDeviator = 3, kVolumetric = 4, kPore = 5;
const Target kTargets[] = {
    {"sigma3_kPa", "sigma3", Quantity::kStress},
    {"layers", "layers", Quantity::kCount},
    {"axial_strain", "axial_strain", Quantity::kStrain},
    {"deviator_stress_kPa", "deviator_stress", Quantity::kStress},
    {"volumetric_strain", "volumetric_strain", Quantity::kStrain},
    {"pore_pressure_kPa", "pore_pressure", Quantity::kStress},
};
constexpr int kTargetCount = 6;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string TrimText(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

std::string TargetList() {
  std::string s;
  for (const auto& t : kTargets) s += (s.empty() ? "" : ", ") + std::string(t.name);
  return s;
}

int TargetIndex(const std::string& name) {
  for (int k = 0; k < kTargetCount; ++k)
    if (name == kTargets[k].name || name == kTargets[k].alias) return k;
  return -1;
}

// "Axial strain (%)" -> base "Axial strain", unit "%"; also "[...]".
void SplitUnit(const std::string& header, std::string* base, std::string* unit) {
  const std::string h = TrimText(header);
  unit->clear();
  *base = h;
  if (h.empty()) return;
  const char close = h.back();
  const char open = close == ')' ? '(' : close == ']' ? '[' : 0;
  if (!open) return;
  const size_t at = h.rfind(open);
  if (at == std::string::npos || at == 0) return;
  *unit = TrimText(h.substr(at + 1, h.size() - at - 2));
  *base = TrimText(h.substr(0, at));
}

struct Unit {
  double factor = 1;   // to kPa or to a fraction
  bool given = false;  // named in the header (else implied or detected)
};

bool UnitFor(Quantity q, const std::string& text, Unit* u) {
  const std::string t = Lower(text);
  u->given = !t.empty();
  if (t.empty()) return true;
  static const std::pair<const char*, double> stress[] = {
      {"kpa", 1},           {"kn/m2", 1},    {"kn/m^2", 1},        {"kn/m\xC2\xB2", 1},
      {"pa", 1e-3},         {"n/m2", 1e-3},  {"n/m^2", 1e-3},      {"mpa", 1e3},
      {"n/mm2", 1e3},       {"n/mm^2", 1e3}, {"psi", 6.894757293}, {"kgf/cm2", 98.0665},
      {"kgf/cm^2", 98.0665}};
  static const std::pair<const char*, double> strain[] = {
      {"%", 0.01},     {"percent", 0.01}, {"pct", 0.01}, {"-", 1},
      {"fraction", 1}, {"m/m", 1},        {"mm/mm", 1}};
  if (q == Quantity::kStress) {
    for (const auto& [n, f] : stress)
      if (t == n) return u->factor = f, true;
  } else if (q == Quantity::kStrain) {
    for (const auto& [n, f] : strain)
      if (t == n) return u->factor = f, true;
  } else if (t == "-") {
    return true;
  }
  return false;
}

const char* UnitsKnown(Quantity q) {
  return q == Quantity::kStress   ? "kPa, Pa, MPa, kN/m2, psi"
         : q == Quantity::kStrain ? "% or - (a fraction)"
                                  : "none";
}

struct Column {
  int index = -1;
  Unit unit;
  std::string header;
};

struct RawTest {
  double sigma3 = 0;
  int layers = 0;
  std::vector<double> e, q, ev, u;
  std::vector<int> lines;
};

std::string TestName(double s3, int layers) {
  return fmt::format("the test at sigma3 = {:g} kPa, {} layer{}", s3, layers,
                     layers == 1 ? "" : "s");
}

// Applies a permutation to each non-empty vector.
void Reorder(const std::vector<size_t>& order, RawTest* t) {
  auto apply = [&](auto& v) {
    if (v.empty()) return;
    auto w = v;
    for (size_t k = 0; k < order.size(); ++k) w[k] = v[order[k]];
    v = std::move(w);
  };
  apply(t->e);
  apply(t->q);
  apply(t->ev);
  apply(t->u);
  apply(t->lines);
}
}  // namespace

bool LabImportOptions::IsValid(std::string* error) const {
  std::string e;
  if (!(negative_q_tolerance_kpa >= 0))
    e = "the negative-q tolerance must be >= 0 kPa (0 = automatic)";
  else if (!(sigma3_kpa >= 0))
    e = fmt::format("sigma3 = {:g} kPa must be positive (the confining pressure)", sigma3_kpa);
  else if (layers < -1 || layers > 20)
    e = fmt::format("layers = {} must be a whole number of geogrid layers, 0 to 20", layers);
  for (const auto& [k, v] : columns)
    if (e.empty() && TargetIndex(k) < 0)
      e = "unknown column '" + k + "' in the column map; the columns are " + TargetList();
  if (e.empty()) return true;
  if (error) *error = e;
  return false;
}

std::map<std::string, std::string> ParseColumnMap(const std::string& text) {
  std::map<std::string, std::string> out;
  // Split at commas that start a new "name=" item, so a header may hold a
  // comma only if quoted in the file; here items are name=header pairs.
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find(',', start);
    if (end == std::string::npos) end = text.size();
    const std::string item = TrimText(text.substr(start, end - start));
    start = end + 1;
    if (item.empty()) {
      if (end == text.size()) break;
      continue;
    }
    const size_t eq = item.find('=');
    if (eq == std::string::npos)
      throw std::invalid_argument("--columns: '" + item +
                                  "' is not NAME=HEADER (e.g. \"axial_strain=Axial strain "
                                  "(%),deviator_stress_kPa=Deviator (kPa)\")");
    const std::string name = TrimText(item.substr(0, eq)), header = TrimText(item.substr(eq + 1));
    const int k = TargetIndex(name);
    if (k < 0)
      throw std::invalid_argument("--columns: unknown column '" + name + "'; the columns are " +
                                  TargetList());
    if (header.empty()) throw std::invalid_argument("--columns: '" + name + "=' names no header");
    if (out.count(kTargets[k].name))
      throw std::invalid_argument("--columns: '" + name + "' is mapped twice");
    out[kTargets[k].name] = header;
    if (end == text.size()) break;
  }
  return out;
}

double RecordingNoiseSd(const std::vector<double>& x, const std::vector<double>& y) {
  const size_t n = std::min(x.size(), y.size());
  if (n < 5) return 0;
  std::vector<double> r;
  for (size_t i = 1; i + 1 < n; ++i) {
    const double span = x[i + 1] - x[i - 1];
    if (!(span > 0)) continue;
    const double w = (x[i + 1] - x[i]) / span;  // weight of the left neighbour
    const double pred = w * y[i - 1] + (1 - w) * y[i + 1];
    r.push_back(std::fabs(y[i] - pred) / std::sqrt(1 + w * w + (1 - w) * (1 - w)));
  }
  if (r.empty()) return 0;
  std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
  return 1.4826 * r[r.size() / 2];
}

LabData ParseLabCsv(const std::string& text, const std::string& source, const LabImportOptions& o) {
  std::string invalid;
  if (!o.IsValid(&invalid)) throw std::invalid_argument(invalid);
  const CsvTable t = ReadCsvTable(text, source);
  LabData lab;
  lab.metadata = t.meta;
  lab.source = source;
  auto warn = [&](const std::string& w) { lab.warnings.push_back(source + ": " + w); };
  if (t.crlf || t.bom)
    warn(std::string(t.crlf ? "Windows line endings (CRLF)" : "") +
         (t.crlf && t.bom ? " and " : "") + (t.bom ? "a UTF-8 byte-order mark" : "") +
         " read as plain text");

  // Which header is which column, and in what unit.
  std::string headers;
  for (const auto& h : t.header) headers += (headers.empty() ? "'" : ", '") + h + "'";
  Column col[kTargetCount];
  std::vector<int> owner(t.header.size(), -1);
  for (int k = 0; k < kTargetCount; ++k) {
    const Target& tg = kTargets[k];
    const auto m = o.columns.find(tg.name);
    for (size_t c = 0; c < t.header.size(); ++c) {
      std::string base, unit;
      SplitUnit(t.header[c], &base, &unit);
      bool match;
      if (m != o.columns.end()) {
        match = Lower(TrimText(t.header[c])) == Lower(m->second);
      } else {
        const std::string b = Lower(base);
        match = b == Lower(tg.name) || b == Lower(tg.alias);
        // "deviator_stress_kPa" names its unit.
        if (match && unit.empty() && b == Lower(tg.name) && tg.quantity == Quantity::kStress)
          unit = "kPa";
      }
      if (!match) continue;
      if (col[k].index >= 0)
        FailAt(source, t.header_line,
               "the columns '" + col[k].header + "' and '" + t.header[c] + "' both read as " +
                   tg.name + "; map one with --columns \"" + tg.name + "=HEADER\"");
      if (owner[c] >= 0)
        FailAt(source, t.header_line,
               "column '" + t.header[c] + "' is mapped to both " + kTargets[owner[c]].name +
                   " and " + tg.name);
      if (!UnitFor(tg.quantity, unit, &col[k].unit))
        FailAt(source, t.header_line,
               "column '" + t.header[c] + "': '" + unit + "' is not a unit of " + tg.name +
                   "; use " + UnitsKnown(tg.quantity));
      col[k].index = static_cast<int>(c);
      col[k].header = t.header[c];
      owner[c] = k;
    }
    if (m != o.columns.end() && col[k].index < 0)
      FailAt(source, t.header_line,
             "--columns maps " + std::string(tg.name) + " to '" + m->second +
                 "', which is not a column of this file (its columns: " + headers + ")");
  }
  for (int k : {kAxial, kDeviator})
    if (col[k].index < 0)
      FailAt(source, t.header_line,
             std::string("missing column '") + kTargets[k].name + "' (the file's columns: " +
                 headers + "); name it so in the header, or map it: --columns \"" +
                 kTargets[k].name + "=HEADER\"");
  {
    std::string ignored;
    for (size_t c = 0; c < t.header.size(); ++c)
      if (owner[c] < 0) ignored += (ignored.empty() ? "" : ", ") + t.header[c];
    if (!ignored.empty())
      warn("columns not used by demcal, ignored: " + ignored +
           " (map one with --columns NAME=HEADER if it is one of " + TargetList() + ")");
  }

  // Per-file sigma3 and layers where there is no column.
  double file_sigma3 = 0;
  int file_layers = 0;
  auto meta_number = [&](const char* key, double* v) {
    const auto it = t.meta.find(key);
    if (it == t.meta.end()) return false;
    if (!ParseNumberCell(TrimText(it->second), v))
      FailAt(source, 1,
             std::string("the line '# ") + key + ": " + it->second + "' holds no plain number");
    return true;
  };
  if (col[kSigma3].index < 0) {
    double v = 0;
    if (o.sigma3_kpa > 0) {
      file_sigma3 = o.sigma3_kpa;
      warn(fmt::format("no sigma3_kPa column: every row taken at sigma3 = {:g} kPa (as given)",
                       file_sigma3));
    } else if (meta_number("sigma3_kPa", &v)) {
      file_sigma3 = v;
    } else {
      FailAt(source, t.header_line,
             "no sigma3_kPa column: give the confining pressure of this file with --sigma3 KPA, "
             "or a line '# sigma3_kPa: 100', or a sigma3_kPa column (the file's columns: " +
                 headers + ")");
    }
    if (!(file_sigma3 > 0))
      FailAt(source, t.header_line, "sigma3 must be positive (confining pressure in kPa)");
  } else if (o.sigma3_kpa > 0) {
    warn("the file has a sigma3_kPa column; the given sigma3 is not used for it");
  }
  if (col[kLayers].index < 0) {
    double v = 0;
    if (o.layers >= 0) {
      file_layers = o.layers;
    } else if (meta_number("layers", &v)) {
      if (v < 0 || v != std::floor(v) || v > 20)
        FailAt(source, 1, "'# layers:' must be a whole number of geogrid layers");
      file_layers = static_cast<int>(v);
    } else {
      warn(
          "no layers column: taken as plain soil (0 geogrid layers); give --layers N for a "
          "reinforced test");
    }
  } else if (o.layers >= 0) {
    warn("the file has a layers column; the given layers are not used for it");
  }

  // Rows -> tests (each test's rows contiguous).
  const bool comma_decimals_possible = t.delimiter != ',';
  bool comma_decimals = false;
  size_t last_used = 0;
  for (int k = 0; k < kTargetCount; ++k)
    if (col[k].index >= 0) last_used = std::max(last_used, static_cast<size_t>(col[k].index));
  std::vector<RawTest> tests;
  std::set<std::pair<long long, int>> seen;
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    const int ln = t.lines[r];
    bool extra = false;
    for (size_t c = t.header.size(); c < row.size(); ++c) extra = extra || !row[c].empty();
    if (extra || row.size() <= last_used)
      FailAt(source, ln,
             fmt::format("has {} cells, the header has {}{}", row.size(), t.header.size(),
                         t.delimiter == ',' ? "; if the file writes decimal commas, its cells "
                                              "must be separated by ';' or tabs"
                                            : ""));
    auto get = [&](int k) {
      const std::string& cell = row[col[k].index];
      double v = 0;
      std::string c = cell;
      if (comma_decimals_possible && c.find(',') != std::string::npos &&
          c.find('.') == std::string::npos) {
        std::replace(c.begin(), c.end(), ',', '.');
        if (ParseNumberCell(c, &v)) comma_decimals = true;
      }
      if (!ParseNumberCell(c, &v))
        FailAt(source, ln,
               "column '" + col[k].header + "' holds '" + cell +
                   "', not a number; write plain decimal numbers (no units in cells)");
      return v;
    };
    const double s3 =
        col[kSigma3].index >= 0 ? get(kSigma3) * col[kSigma3].unit.factor : file_sigma3;
    const double lay = col[kLayers].index >= 0 ? get(kLayers) : file_layers;
    if (!(s3 > 0)) FailAt(source, ln, "sigma3_kPa must be positive (confining pressure in kPa)");
    if (lay < 0 || lay != std::floor(lay) || lay > 20)
      FailAt(source, ln, "layers must be a whole number of geogrid layers (0 for plain soil)");
    const int layers = static_cast<int>(lay);
    if (tests.empty() || std::fabs(tests.back().sigma3 - s3) > 1e-9 ||
        tests.back().layers != layers) {
      const auto key = std::make_pair(std::llround(s3 * 1e6), layers);
      if (seen.count(key))
        FailAt(source, ln,
               TestName(s3, layers) +
                   " appears twice (duplicate test, or its rows are not contiguous); keep each "
                   "test's rows together, once");
      seen.insert(key);
      tests.push_back(RawTest{s3, layers, {}, {}, {}, {}, {}});
    }
    RawTest& rt = tests.back();
    rt.e.push_back(get(kAxial));
    rt.q.push_back(get(kDeviator) * col[kDeviator].unit.factor);
    if (col[kVolumetric].index >= 0) rt.ev.push_back(get(kVolumetric));
    if (col[kPore].index >= 0) rt.u.push_back(get(kPore) * col[kPore].unit.factor);
    rt.lines.push_back(ln);
  }
  if (tests.empty()) FailAt(source, t.header_line, "no data rows");
  if (comma_decimals)
    warn(std::string("decimal commas read as decimal points (cells separated by '") +
         (t.delimiter == '\t' ? "tab" : ";") + "')");

  // Strain unit: named, or percent when the axial strain exceeds 0.5 (50% as
  // a fraction, beyond any triaxial test). The volumetric strain without a
  // unit of its own takes the axial strain's.
  double axial_factor = col[kAxial].unit.factor;
  if (!col[kAxial].unit.given) {
    double emax = 0;
    for (const auto& rt : tests)
      for (double e : rt.e) emax = std::max(emax, e);
    if (emax > 0.5) {
      axial_factor = 0.01;
      warn(fmt::format(
          "axial_strain reaches {:g}: read as percent and converted to fractions ({:g}% = "
          "{:g}); name the unit in the header (e.g. 'axial_strain (%)') to say so",
          emax, emax, emax / 100));
    }
  }
  const double vol_factor =
      col[kVolumetric].unit.given ? col[kVolumetric].unit.factor : axial_factor;

  for (RawTest& rt : tests) {
    const std::string name = TestName(rt.sigma3, rt.layers);
    for (double& e : rt.e) e *= axial_factor;
    for (double& v : rt.ev) v *= vol_factor;
    for (size_t i = 0; i < rt.e.size(); ++i) {
      if (rt.e[i] < -1e-6)
        FailAt(source, rt.lines[i],
               fmt::format("axial_strain {:g} is negative; strains are compression-positive "
                           "(flip the column's sign if the rig records compression negative)",
                           rt.e[i]));
      if (rt.e[i] > 1.0)
        FailAt(source, rt.lines[i],
               fmt::format("axial_strain {:g} is over 100%; give strains as fractions (15% = "
                           "0.15) or name the unit in the header ('axial_strain (%)')",
                           rt.e[i]));
      rt.e[i] = std::max(0.0, rt.e[i]);
    }
    // Out of order: an unload-reload loop (strain and q falling together over
    // three or more rows) cannot be compared with a monotonic test; shuffled
    // rows (a spreadsheet sorted by another column) can be sorted back.
    size_t decreases = 0, run = 0, run_start = 0;
    for (size_t i = 1; i < rt.e.size(); ++i) {
      if (rt.e[i] < rt.e[i - 1]) {
        ++decreases;
        if (run++ == 0) run_start = i - 1;
        if (run >= 3 && rt.q[i] < rt.q[run_start])
          FailAt(source, rt.lines[run_start],
                 fmt::format("{}: the axial strain and q fall together from here to line {}: "
                             "an unload-reload loop? demcal compares monotonic loading; keep "
                             "only the loading branch's rows",
                             name, rt.lines[i]));
      } else {
        run = 0;
      }
    }
    if (decreases > 0) {
      std::vector<size_t> order(rt.e.size());
      std::iota(order.begin(), order.end(), 0);
      std::stable_sort(order.begin(), order.end(),
                       [&](size_t a, size_t b) { return rt.e[a] < rt.e[b]; });
      int first_bad = 0;
      for (size_t i = 1; i < rt.e.size() && !first_bad; ++i)
        if (rt.e[i] < rt.e[i - 1]) first_bad = rt.lines[i];
      Reorder(order, &rt);
      warn(
          fmt::format("{}: rows not in strain order (the first at line {}, {} in all): sorted by "
                      "axial strain",
                      name, first_bad, decreases));
    }
    // Repeated strains: one point, the mean of their readings.
    TriaxialRecord rec;
    rec.sigma3_kpa = rt.sigma3;
    rec.layers = rt.layers;
    rec.first_line = rt.lines.front();
    rec.source = source;
    size_t merged = 0;
    for (size_t i = 0; i < rt.e.size();) {
      size_t j = i + 1;
      while (j < rt.e.size() && rt.e[j] == rt.e[i]) ++j;
      const double m = static_cast<double>(j - i);
      auto mean = [&](const std::vector<double>& v) {
        double s = 0;
        for (size_t k = i; k < j; ++k) s += v[k];
        return s / m;
      };
      rec.axial_strain.push_back(rt.e[i]);
      rec.deviator_stress_kpa.push_back(mean(rt.q));
      if (!rt.ev.empty()) rec.volumetric_strain.push_back(mean(rt.ev));
      if (!rt.u.empty()) rec.pore_pressure_kpa.push_back(mean(rt.u));
      merged += j - i - 1;
      i = j;
    }
    if (merged > 0)
      warn(
          fmt::format("{}: {} rows repeat an earlier row's axial strain: merged, the readings "
                      "at one strain averaged",
                      name, merged));
    if (rec.axial_strain.size() < 3)
      FailAt(source, rec.first_line,
             name + " has fewer than 3 points at distinct strains; a curve needs more");
    if (rec.axial_strain.front() > 1e-6)
      warn(
          fmt::format("{}: the first reading is at axial strain {:.4g}% (not 0); the curve is "
                      "compared from there",
                      name, 100 * rec.axial_strain.front()));
    // q below zero: an offset of the load cell (or the DEM's first point a
    // fraction of a kPa off the servo target) within the recording's own noise
    // or the tolerance; beyond it, a sign error or an extension test.
    std::vector<double>& q = rec.deviator_stress_kpa;
    const double peak = *std::max_element(q.begin(), q.end());
    if (!(peak > 0))
      FailAt(source, rec.first_line,
             name +
                 ": q is never positive: a sign error (compression recorded negative?) or an "
                 "extension test; demcal takes triaxial compression, q > 0 (flip the column's "
                 "sign if it is compression)");
    if (o.q_offset == QOffset::kSubtract) {
      if (rec.axial_strain.front() <= 1e-4) {
        const double off = q.front();
        for (double& v : q) v -= off;
        warn(
            fmt::format("{}: q offset {:.4g} kPa (its first reading) subtracted from every "
                        "reading",
                        name, off));
      } else {
        warn(name + ": q offset not subtracted: the first reading is not at zero strain");
      }
    }
    const double noise = RecordingNoiseSd(rec.axial_strain, q);
    const bool automatic = o.negative_q_tolerance_kpa <= 0;
    // 5% of sigma3: a consolidation stopped within 1% of sigma3 on the axial
    // and the radial boundary (the DEM's tolerance) starts q 2% of sigma3
    // off, and platens that start at full speed relax the axial stress by
    // another ~2.5% of sigma3 in the first 0.02% of strain (demcal at scale
    // 4, 100 kPa: q -2.4 kPa).
    const double tol = automatic ? std::max({0.02 * peak, 0.05 * rec.sigma3_kpa, 3 * noise})
                                 : o.negative_q_tolerance_kpa;
    const std::string why =
        automatic ? fmt::format(
                        "the largest of 2% of the peak {:.4g} kPa, 5% of sigma3 and 3 x "
                        "its noise s.d. {:.3g} kPa",
                        peak, noise)
                  : std::string("as given");
    size_t negative = 0;
    double lowest = 0, at = 0;
    for (size_t i = 0; i < q.size(); ++i) {
      if (q[i] >= 0) continue;
      if (-q[i] > tol) {
        int line = rec.first_line;
        for (size_t k = 0; k < rt.e.size(); ++k)
          if (rt.e[k] == rec.axial_strain[i]) line = rt.lines[k];
        FailAt(source, line,
               fmt::format("{}: deviator_stress_kPa {:.4g} at axial strain {:.4g}% is negative "
                           "beyond the tolerance {:.3g} kPa ({}): a sign error, or an extension "
                           "test? If it is a load-cell offset, give --q-tolerance KPA or "
                           "--q-offset subtract",
                           name, q[i], 100 * rec.axial_strain[i], tol, why));
      }
      ++negative;
      if (q[i] < lowest) lowest = q[i], at = rec.axial_strain[i];
    }
    if (negative > 0)
      warn(
          fmt::format("{}: q below zero at {} reading{} (lowest {:.3g} kPa at axial strain "
                      "{:.3g}%), within the tolerance {:.3g} kPa ({}): kept as recorded",
                      name, negative, negative == 1 ? "" : "s", lowest, 100 * at, tol, why));
    lab.tests.push_back(std::move(rec));
  }
  return lab;
}

void MergeLabData(LabData* lab, const LabData& more) {
  for (const auto& t : more.tests) {
    const TriaxialRecord* dup = lab->Find(t.sigma3_kpa, t.layers);
    if (dup)
      throw std::invalid_argument(fmt::format(
          "{} is in {} (line {}) and in {} (line {}); give each test once",
          TestName(t.sigma3_kpa, t.layers), dup->source, dup->first_line, t.source, t.first_line));
    lab->tests.push_back(t);
  }
  lab->source += (lab->source.empty() ? "" : " + ") + more.source;
  lab->warnings.insert(lab->warnings.end(), more.warnings.begin(), more.warnings.end());
  for (const auto& [k, v] : more.metadata) lab->metadata.emplace(k, v);
}

}  // namespace demcal
