// Small SVG line plots for training curves and reports (no plotting dependency).
#pragma once
#include <string>
#include <vector>

namespace lm::cli {

struct Series {
  std::string name;
  std::vector<double> x, y;
};

/// One SVG chart with a line per series, axes with min/max labels, a legend. logY plots log10(y).
std::string svgLinePlot(const std::string& title, const std::string& xLabel, const std::vector<Series>& series,
                        bool logY = false);

}  // namespace lm::cli
