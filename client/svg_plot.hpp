// Hand-written SVG scatter/line plots: linear or logarithmic axes, labelled, with a legend.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace jamflow::client {

struct Series {
  std::string label;  // legend text, e.g. "(0.85, 20)"
  std::vector<std::pair<double, double>> points;
  bool markers = true;  // a circle at each point
  bool line = false;    // a polyline through the points, in the order given
  bool dashed = false;  // for reference curves (fits, master curves)
};

struct Plot {
  std::string title;
  std::string x_label;
  std::string y_label;
  bool x_log = false;
  bool y_log = false;
  std::vector<Series> series;
};

// The SVG document (UTF-8, 720 x 480 user units). Each series is one
// <g class="series" data-label="..."> and has one <g class="legend-entry"> in the legend.
// On a log axis, points with a coordinate <= 0 cannot be drawn: they are left out and
// counted in an XML comment. A plot without drawable points still has its axes and the
// text "no data to plot".
std::string render_svg(const Plot& plot);

// Text escaped for XML character data and attribute values.
std::string xml_escape(const std::string& text);

// Axis ticks between lo and hi: decades (and 2, 5 between them when few decades) on a log
// axis, 1-2-5 steps on a linear one. Exposed for tests.
std::vector<double> axis_ticks(double lo, double hi, bool log_axis);

}  // namespace jamflow::client
