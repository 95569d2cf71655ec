#include "gnuplot_figure.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace demcal {

namespace {
std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string Range(double lo, double hi) {
  auto f = [](double v) { return std::isnan(v) ? std::string("*") : std::to_string(v); };
  return "[" + f(lo) + ":" + f(hi) + "]";
}
}  // namespace

namespace {
void RunGnuplot(const std::string& base, const std::string& script_text) {
  const std::string script = base + ".gp";
  {
    std::ofstream g(script);
    g << script_text;
  }
  const std::string cmd = "gnuplot " + Quote(script) + " 2>" + Quote(base + ".gplog");
  if (std::system(cmd.c_str()) != 0)
    throw std::runtime_error("gnuplot failed drawing " + base + " (see " + base +
                             ".gplog); install gnuplot-nox (runs/setup.sh does)");
  std::filesystem::remove(base + ".gplog");
  std::filesystem::remove(script);
}
}  // namespace

void RenderHeatMap(const HeatMap& map, const std::string& dir, const std::string& name) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  const std::string base = (fs::path(dir) / name).string();
  const std::string data = base + ".plotdata";
  double zmax = 0;
  {
    std::ofstream d(data);
    d.precision(10);
    for (size_t r = 0; r < map.rows.size(); ++r) {
      for (size_t k = 0; k < map.x[r].size(); ++k) {
        d << map.x[r][k] << " " << r << " " << map.z[r][k] << "\n";
        if (std::isfinite(map.z[r][k])) zmax = std::max(zmax, std::fabs(map.z[r][k]));
      }
    }
  }
  if (!(zmax > 0)) zmax = 1;
  std::string g = "set title " + Quote(map.title) + "\nset xlabel " + Quote(map.xlabel) +
                  "\nset cblabel " + Quote(map.colorbar_label) + "\n";
  g += "set palette defined (-1 '#2166ac', 0 '#f7f7f7', 1 '#b2182b')\n";
  g += "set cbrange [" + std::to_string(-zmax) + ":" + std::to_string(zmax) + "]\n";
  g += "set yrange [-0.5:" + std::to_string(map.rows.size() - 0.5) + "]\nset ytics (";
  for (size_t r = 0; r < map.rows.size(); ++r)
    g += (r ? ", " : "") + Quote(map.rows[r]) + " " + std::to_string(r);
  g += ")\nset lmargin 22\nunset key\n";
  // Cells as boxes (x half-width from the spacing), coloured by value.
  g += "plot " + Quote(data) + " using 1:2:(0.5*" +
       std::to_string(map.x.empty() || map.x[0].size() < 2 ? 0.01 : map.x[0][1] - map.x[0][0]) +
       "):(0.45):3 with boxxyerror fs solid 1.0 noborder lc palette\n";
  const std::string script =
      "set terminal pngcairo size 1000,650 noenhanced font 'Sans,11'\nset output " +
      Quote(base + ".png") + "\n" + g +
      "set terminal svg size 1000,650 noenhanced font 'Sans,11' background rgb 'white'\n"
      "set output " +
      Quote(base + ".svg") + "\nreplot\nunset output\n";
  RunGnuplot(base, script);
  fs::remove(data);
}

void RenderFigure(const PlotFigure& fig, const std::string& dir, const std::string& name) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  const fs::path base = fs::path(dir) / name;
  const std::string data = base.string() + ".plotdata";
  const std::string script = base.string() + ".gp";
  {
    std::ofstream d(data);
    d.precision(10);
    for (const auto& s : fig.series) {
      for (size_t i = 0; i < s.x.size(); ++i) d << s.x[i] << " " << s.y[i] << "\n";
      d << "\n\n";  // next gnuplot index
    }
  }
  std::ofstream g(script);
  g << "set title " << Quote(fig.title) << "\n"
    << "set xlabel " << Quote(fig.xlabel) << "\nset ylabel " << Quote(fig.ylabel) << "\n"
    << "set grid\nset key " << fig.key << " box opaque\n"
    << "set xrange " << Range(fig.xmin, fig.xmax) << "\nset yrange " << Range(fig.ymin, fig.ymax)
    << "\n";
  if (fig.equal_axes) g << "set size ratio -1\n";
  if (!fig.xtics.empty()) {
    g << "set xtics rotate by -30 (";
    for (size_t k = 0; k < fig.xtics.size(); ++k)
      g << (k ? ", " : "") << Quote(fig.xtics[k].second) << " " << fig.xtics[k].first;
    g << ")\nset bmargin 8\n";
  }
  std::string plot = "plot ";
  for (size_t k = 0; k < fig.series.size(); ++k) {
    const auto& s = fig.series[k];
    if (k) plot += ", \\\n     ";
    plot += Quote(data) + " index " + std::to_string(k) + " using 1:2 with " + s.style;
    if (!s.color.empty()) plot += " lc rgb " + Quote(s.color);
    plot += " lw 2 dt " + std::to_string(s.dash);
    if (s.style.find("points") != std::string::npos) plot += " pt 7 ps 0.8";
    plot += s.title.empty() ? " notitle" : " title " + Quote(s.title);
  }
  g << "set terminal pngcairo size 900,650 noenhanced font 'Sans,11'\n"
    << "set output " << Quote(base.string() + ".png") << "\n"
    << plot << "\n"
    << "set terminal svg size 900,650 noenhanced font 'Sans,11' background rgb 'white'\n"
    << "set output " << Quote(base.string() + ".svg") << "\n"
    << "replot\nunset output\n";
  g.close();
  const std::string cmd = "gnuplot " + Quote(script) + " 2>" + Quote(base.string() + ".gplog");
  if (std::system(cmd.c_str()) != 0) {
    throw std::runtime_error("gnuplot failed drawing " + base.string() + " (see " + base.string() +
                             ".gplog); install gnuplot-nox (runs/setup.sh does)");
  }
  fs::remove(base.string() + ".gplog");
  fs::remove(script);
  fs::remove(data);
}

}  // namespace demcal
