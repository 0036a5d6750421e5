// SVG rendering of CLI plots.
#include "svg_plot.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "table.hpp"

namespace jamflow::client {
namespace {

constexpr double k_width = 720.0;
constexpr double k_height = 480.0;
constexpr double k_left = 90.0;    // room for y tick labels and the y label
constexpr double k_right = 200.0;  // room for the legend
constexpr double k_top = 40.0;
constexpr double k_bottom = 60.0;  // room for x tick labels and the x label

// Colour-blind-safe palette (Okabe and Ito), then repeated with other marker fills.
constexpr std::array<const char*, 8> k_palette = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                                  "#E69F00", "#56B4E9", "#000000", "#F0E442"};

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return !(lo <= hi); }
};

bool drawable(double v, bool log_axis) { return std::isfinite(v) && (!log_axis || v > 0.0); }

// Pads a data range into an axis range; log axes snap to whole decades.
Range axis_range(Range r, bool log_axis) {
  if (r.empty()) return log_axis ? Range{1.0, 10.0} : Range{0.0, 1.0};
  if (log_axis) {
    double lo = std::pow(10.0, std::floor(std::log10(r.lo)));
    double hi = std::pow(10.0, std::ceil(std::log10(r.hi)));
    if (lo == hi) {
      lo /= 10.0;
      hi *= 10.0;
    }
    return {lo, hi};
  }
  double span = r.hi - r.lo;
  if (span == 0.0) span = r.lo == 0.0 ? 1.0 : std::abs(r.lo) * 0.2;
  return {r.lo - 0.05 * span, r.hi + 0.05 * span};
}

std::string num(double v) { return format_number(v, 6); }

std::string tick_label(double v, bool log_axis) {
  if (log_axis) {
    const double e = std::log10(v);
    if (std::abs(e - std::round(e)) < 1e-9) {
      const int exponent = static_cast<int>(std::round(e));
      if (exponent >= -2 && exponent <= 3) return format_number(v, 3);
      return "1e" + std::to_string(exponent);
    }
    return format_number(v, 2);
  }
  if (std::abs(v) < 1e-12) return "0";
  return format_number(v, 4);
}

}  // namespace

std::string xml_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default:
        // Control characters other than tab and newline are not allowed in XML 1.0.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n') {
          out += ' ';
        } else {
          out += c;
        }
    }
  }
  return out;
}

std::vector<double> axis_ticks(double lo, double hi, bool log_axis) {
  std::vector<double> ticks;
  if (!(lo < hi)) return ticks;
  if (log_axis) {
    const int first = static_cast<int>(std::floor(std::log10(lo) + 1e-9));
    const int last = static_cast<int>(std::ceil(std::log10(hi) - 1e-9));
    const bool fine = last - first <= 2;
    for (int e = first; e <= last; ++e) {
      const double decade = std::pow(10.0, e);
      for (const double m : fine ? std::vector<double>{1.0, 2.0, 5.0} : std::vector<double>{1.0}) {
        const double t = m * decade;
        if (t >= lo * (1 - 1e-9) && t <= hi * (1 + 1e-9)) ticks.push_back(t);
      }
    }
    return ticks;
  }
  const double raw = (hi - lo) / 6.0;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (const double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * magnitude;
    if (step >= raw) break;
  }
  for (double t = std::ceil(lo / step) * step; t <= hi + step * 1e-9; t += step) {
    ticks.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
  }
  return ticks;
}

std::string render_svg(const Plot& plot) {
  Range xr;
  Range yr;
  std::size_t dropped = 0;
  for (const auto& s : plot.series) {
    for (const auto& [x, y] : s.points) {
      if (drawable(x, plot.x_log) && drawable(y, plot.y_log)) {
        xr.add(x);
        yr.add(y);
      } else {
        ++dropped;
      }
    }
  }
  const bool no_data = xr.empty();
  xr = axis_range(xr, plot.x_log);
  yr = axis_range(yr, plot.y_log);

  const double plot_w = k_width - k_left - k_right;
  const double plot_h = k_height - k_top - k_bottom;
  auto fx = [&](double v) { return plot.x_log ? std::log10(v) : v; };
  auto fy = [&](double v) { return plot.y_log ? std::log10(v) : v; };
  auto px = [&](double x) { return k_left + (fx(x) - fx(xr.lo)) / (fx(xr.hi) - fx(xr.lo)) * plot_w; };
  auto py = [&](double y) { return k_top + plot_h - (fy(y) - fy(yr.lo)) / (fy(yr.hi) - fy(yr.lo)) * plot_h; };

  std::string svg;
  svg += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  svg += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(k_width) + "\" height=\"" + num(k_height) +
         "\" viewBox=\"0 0 " + num(k_width) + " " + num(k_height) +
         "\" font-family=\"Helvetica, Arial, sans-serif\" font-size=\"13\">\n";
  svg += "<title>" + xml_escape(plot.title) + "</title>\n";
  if (dropped > 0) {
    svg += "<!-- " + std::to_string(dropped) + " point(s) not drawable on the log axes (value <= 0) -->\n";
  }
  svg += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg += "<text class=\"title\" x=\"" + num(k_left + plot_w / 2) +
         "\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">" + xml_escape(plot.title) + "</text>\n";

  // Axes, ticks and grid.
  svg += "<g class=\"axes\" stroke=\"black\" fill=\"none\">\n";
  svg += "<rect x=\"" + num(k_left) + "\" y=\"" + num(k_top) + "\" width=\"" + num(plot_w) + "\" height=\"" +
         num(plot_h) + "\"/>\n";
  svg += "</g>\n<g class=\"ticks\" font-size=\"11\">\n";
  for (const double t : axis_ticks(xr.lo, xr.hi, plot.x_log)) {
    const double x = px(t);
    svg += "<line x1=\"" + num(x) + "\" y1=\"" + num(k_top) + "\" x2=\"" + num(x) + "\" y2=\"" + num(k_top + plot_h) +
           "\" stroke=\"#dddddd\"/>\n";
    svg += "<line x1=\"" + num(x) + "\" y1=\"" + num(k_top + plot_h) + "\" x2=\"" + num(x) + "\" y2=\"" +
           num(k_top + plot_h + 5) + "\" stroke=\"black\"/>\n";
    svg += "<text x=\"" + num(x) + "\" y=\"" + num(k_top + plot_h + 18) + "\" text-anchor=\"middle\">" +
           xml_escape(tick_label(t, plot.x_log)) + "</text>\n";
  }
  for (const double t : axis_ticks(yr.lo, yr.hi, plot.y_log)) {
    const double y = py(t);
    svg += "<line x1=\"" + num(k_left) + "\" y1=\"" + num(y) + "\" x2=\"" + num(k_left + plot_w) + "\" y2=\"" + num(y) +
           "\" stroke=\"#dddddd\"/>\n";
    svg += "<line x1=\"" + num(k_left - 5) + "\" y1=\"" + num(y) + "\" x2=\"" + num(k_left) + "\" y2=\"" + num(y) +
           "\" stroke=\"black\"/>\n";
    svg += "<text x=\"" + num(k_left - 8) + "\" y=\"" + num(y + 4) + "\" text-anchor=\"end\">" +
           xml_escape(tick_label(t, plot.y_log)) + "</text>\n";
  }
  svg += "</g>\n";
  svg += "<text class=\"x-label\" x=\"" + num(k_left + plot_w / 2) + "\" y=\"" + num(k_height - 15) +
         "\" text-anchor=\"middle\">" + xml_escape(plot.x_label) + "</text>\n";
  svg += "<text class=\"y-label\" x=\"20\" y=\"" + num(k_top + plot_h / 2) +
         "\" text-anchor=\"middle\" transform=\"rotate(-90 20 " + num(k_top + plot_h / 2) + ")\">" +
         xml_escape(plot.y_label) + "</text>\n";
  if (no_data) {
    svg += "<text class=\"no-data\" x=\"" + num(k_left + plot_w / 2) + "\" y=\"" + num(k_top + plot_h / 2) +
           "\" text-anchor=\"middle\" fill=\"#888888\">no data to plot</text>\n";
  }

  // Data, clipped to the plot area.
  svg += "<defs><clipPath id=\"plot-area\"><rect x=\"" + num(k_left) + "\" y=\"" + num(k_top) + "\" width=\"" +
         num(plot_w) + "\" height=\"" + num(plot_h) + "\"/></clipPath></defs>\n";
  svg += "<g class=\"data\" clip-path=\"url(#plot-area)\">\n";
  for (std::size_t i = 0; i < plot.series.size(); ++i) {
    const Series& s = plot.series[i];
    const std::string colour = k_palette[i % k_palette.size()];
    const bool hollow = (i / k_palette.size()) % 2 == 1;
    svg += "<g class=\"series\" data-label=\"" + xml_escape(s.label) + "\">\n";
    if (s.line) {
      std::string points;
      for (const auto& [x, y] : s.points) {
        if (!drawable(x, plot.x_log) || !drawable(y, plot.y_log)) continue;
        points += num(px(x)) + "," + num(py(y)) + " ";
      }
      if (!points.empty()) points.pop_back();
      svg += "<polyline fill=\"none\" stroke=\"" + colour + "\" stroke-width=\"1.5\"" +
             (s.dashed ? " stroke-dasharray=\"6 4\"" : "") + " points=\"" + points + "\"/>\n";
    }
    if (s.markers) {
      for (const auto& [x, y] : s.points) {
        if (!drawable(x, plot.x_log) || !drawable(y, plot.y_log)) continue;
        svg += "<circle cx=\"" + num(px(x)) + "\" cy=\"" + num(py(y)) + "\" r=\"3.5\" stroke=\"" + colour +
               "\" fill=\"" + (hollow ? "white" : colour) + "\"/>\n";
      }
    }
    svg += "</g>\n";
  }
  svg += "</g>\n";

  // Legend, one entry per series.
  svg += "<g class=\"legend\">\n";
  const double lx = k_left + plot_w + 15;
  for (std::size_t i = 0; i < plot.series.size(); ++i) {
    const Series& s = plot.series[i];
    const std::string colour = k_palette[i % k_palette.size()];
    const bool hollow = (i / k_palette.size()) % 2 == 1;
    const double ly = k_top + 10 + 18.0 * static_cast<double>(i);
    svg += "<g class=\"legend-entry\">";
    if (s.line) {
      svg += "<line x1=\"" + num(lx) + "\" y1=\"" + num(ly) + "\" x2=\"" + num(lx + 20) + "\" y2=\"" + num(ly) +
             "\" stroke=\"" + colour + "\" stroke-width=\"1.5\"" + (s.dashed ? " stroke-dasharray=\"6 4\"" : "") + "/>";
    }
    if (s.markers) {
      svg += "<circle cx=\"" + num(lx + 10) + "\" cy=\"" + num(ly) + "\" r=\"3.5\" stroke=\"" + colour + "\" fill=\"" +
             (hollow ? "white" : colour) + "\"/>";
    }
    svg += "<text x=\"" + num(lx + 26) + "\" y=\"" + num(ly + 4) + "\">" + xml_escape(s.label) + "</text></g>\n";
  }
  svg += "</g>\n</svg>\n";
  return svg;
}

}  // namespace jamflow::client
