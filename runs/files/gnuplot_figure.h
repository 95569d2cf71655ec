// Plots for engineers, drawn by gnuplot (Debian's gnuplot-nox) as PNG and
// SVG: line/point series with axis labels, written next to the CSV results.
#pragma once
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace demcal {

struct PlotSeries {
  std::string title;
  std::vector<double> x, y;
  std::string style = "lines";  // gnuplot 'with' style: lines, points, linespoints
  std::string color;            // e.g. "#1f77b4"; empty = gnuplot's cycle
  int dash = 1;                 // gnuplot dashtype
};

struct PlotFigure {
  std::string title, xlabel, ylabel;
  std::vector<PlotSeries> series;
  bool equal_axes = false;                                // 1:1 aspect (Mohr circles)
  double xmin = NAN, xmax = NAN, ymin = NAN, ymax = NAN;  // NaN = automatic
  std::string key = "top left";
  // Named tick marks on the x axis (bar charts), drawn rotated.
  std::vector<std::pair<double, std::string>> xtics = {};
};

// A map of values over (x, row): one row per labelled item (e.g. a test),
// drawn as coloured cells on a diverging palette centred on zero.
struct HeatMap {
  std::string title, xlabel, colorbar_label;
  std::vector<std::string> rows;       // labels, bottom to top
  std::vector<std::vector<double>> x;  // per row: cell centres
  std::vector<std::vector<double>> z;  // per row: values
};
void RenderHeatMap(const HeatMap& map, const std::string& dir, const std::string& name);

// Writes DIR/NAME.png and DIR/NAME.svg. Throws std::runtime_error when
// gnuplot is missing or fails.
void RenderFigure(const PlotFigure& figure, const std::string& dir, const std::string& name);

}  // namespace demcal
