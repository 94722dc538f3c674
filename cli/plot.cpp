#include "plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace lm::cli {

std::string svgLinePlot(const std::string& title, const std::string& xLabel, const std::vector<Series>& series, bool logY) {
  const double W = 640, H = 400, L = 70, R = 170, T = 40, B = 50;
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  auto fy = [&](double y) { return logY ? std::log10(std::max(y, 1e-12)) : y; };
  for (auto& s : series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]); x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, fy(s.y[i])); y1 = std::max(y1, fy(s.y[i]));
    }
  if (x0 > x1) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
  if (x1 - x0 < 1e-12) x1 = x0 + 1;
  if (y1 - y0 < 1e-12) y1 = y0 + 1;
  auto px = [&](double x) { return L + (x - x0) / (x1 - x0) * (W - L - R); };
  auto py = [&](double y) { return H - B - (fy(y) - y0) / (y1 - y0) * (H - T - B); };
  static const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"};
  std::ostringstream o;
  char buf[256];
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' font-family='sans-serif' font-size='12'>\n";
  o << "<rect width='100%' height='100%' fill='white'/>\n";
  o << "<text x='" << W / 2 << "' y='22' text-anchor='middle' font-size='15'>" << title << "</text>\n";
  o << "<line x1='" << L << "' y1='" << H - B << "' x2='" << W - R << "' y2='" << H - B << "' stroke='black'/>\n";
  o << "<line x1='" << L << "' y1='" << T << "' x2='" << L << "' y2='" << H - B << "' stroke='black'/>\n";
  auto yl = [&](double v) { std::snprintf(buf, sizeof buf, "%.4g", logY ? std::pow(10.0, v) : v); return std::string(buf); };
  o << "<text x='" << L - 6 << "' y='" << H - B << "' text-anchor='end'>" << yl(y0) << "</text>\n";
  o << "<text x='" << L - 6 << "' y='" << T + 10 << "' text-anchor='end'>" << yl(y1) << "</text>\n";
  std::snprintf(buf, sizeof buf, "%.4g", x0);
  o << "<text x='" << L << "' y='" << H - B + 16 << "' text-anchor='middle'>" << buf << "</text>\n";
  std::snprintf(buf, sizeof buf, "%.4g", x1);
  o << "<text x='" << W - R << "' y='" << H - B + 16 << "' text-anchor='middle'>" << buf << "</text>\n";
  o << "<text x='" << (L + W - R) / 2 << "' y='" << H - 12 << "' text-anchor='middle'>" << xLabel << (logY ? " (log y)" : "") << "</text>\n";
  for (size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    o << "<polyline fill='none' stroke-width='2' stroke='" << colors[k % 6] << "' points='";
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
      if (std::isfinite(s.y[i])) {
        std::snprintf(buf, sizeof buf, "%.1f,%.1f ", px(s.x[i]), py(s.y[i]));
        o << buf;
      }
    o << "'/>\n";
    o << "<line x1='" << W - R + 12 << "' y1='" << T + 14 + 18 * k << "' x2='" << W - R + 32 << "' y2='" << T + 14 + 18 * k
      << "' stroke-width='3' stroke='" << colors[k % 6] << "'/>\n";
    o << "<text x='" << W - R + 38 << "' y='" << T + 18 + 18 * k << "'>" << s.name << "</text>\n";
  }
  o << "</svg>\n";
  return o.str();
}

}  // namespace lm::cli
