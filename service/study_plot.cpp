// work-precision.svg: the standard work-precision diagram (error against wall time, both log scaled), one
// polyline with markers per case and variant, written by hand (no plotting tool): decade grid lines and
// labels, minor ticks at 2..9, a legend on the right.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "study.hpp"

namespace snowsph::study {

namespace {

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '&') o += "&amp;";
    else if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

std::string decade_label(int e) {
  if (e >= -3 && e <= 4) {
    std::ostringstream s;
    s << std::pow(10.0, e);
    return s.str();
  }
  return "1e" + std::to_string(e);
}

// Decades [lo, hi] covering the values, at least one wide.
std::pair<int, int> decades(double mn, double mx) {
  int lo = static_cast<int>(std::floor(std::log10(mn) + 1e-9)), hi = static_cast<int>(std::ceil(std::log10(mx) - 1e-9));
  if (hi <= lo) hi = lo + 1;
  return {lo, hi};
}

const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                         "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"};

}  // namespace

std::string work_precision_svg(const std::string& title, const std::vector<PlotLine>& lines,
                               const std::string& x_label) {
  const double W = 880, H = 540, left = 80, right = 330, top = 46, bottom = 64;  // right: the legend
  const double pw = W - left - right, ph = H - top - bottom;
  std::ostringstream o;
  o.precision(6);
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H << "\" viewBox=\"0 0 " << W
    << " " << H << "\" font-family=\"sans-serif\" font-size=\"12\">\n"
    << "<rect width=\"" << W << "\" height=\"" << H << "\" fill=\"white\"/>\n"
    << "<text x=\"" << left + pw / 2 << "\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">" << esc(title) << "</text>\n";
  double xmn = INFINITY, xmx = 0, ymn = INFINITY, ymx = 0;
  for (const auto& L : lines)
    for (const auto& [x, y] : L.points)
      if (x > 0 && y > 0 && std::isfinite(x) && std::isfinite(y)) {
        xmn = std::min(xmn, x); xmx = std::max(xmx, x); ymn = std::min(ymn, y); ymx = std::max(ymx, y);
      }
  if (!(xmx > 0)) {
    o << "<text x=\"" << left + pw / 2 << "\" y=\"" << top + ph / 2
      << "\" text-anchor=\"middle\">no errors to plot</text>\n</svg>\n";
    return o.str();
  }
  const auto [x0, x1] = decades(xmn, xmx);
  const auto [y0, y1] = decades(ymn, ymx);
  auto X = [&](double v) { return left + pw * (std::log10(v) - x0) / (x1 - x0); };
  auto Y = [&](double v) { return top + ph * (1 - (std::log10(v) - y0) / (y1 - y0)); };
  // Grid and ticks.
  o << "<g stroke=\"#ddd\" stroke-width=\"1\">\n";
  for (int e = x0; e <= x1; ++e) o << "<line x1=\"" << X(std::pow(10.0, e)) << "\" y1=\"" << top << "\" x2=\"" << X(std::pow(10.0, e)) << "\" y2=\"" << top + ph << "\"/>\n";
  for (int e = y0; e <= y1; ++e) o << "<line x1=\"" << left << "\" y1=\"" << Y(std::pow(10.0, e)) << "\" x2=\"" << left + pw << "\" y2=\"" << Y(std::pow(10.0, e)) << "\"/>\n";
  o << "</g>\n<g stroke=\"#444\" stroke-width=\"1\">\n";
  for (int e = x0; e < x1; ++e)
    for (int m = 2; m <= 9; ++m) {
      const double xv = X(m * std::pow(10.0, e));
      o << "<line x1=\"" << xv << "\" y1=\"" << top + ph << "\" x2=\"" << xv << "\" y2=\"" << top + ph - 4 << "\"/>\n";
    }
  for (int e = y0; e < y1; ++e)
    for (int m = 2; m <= 9; ++m) {
      const double yv = Y(m * std::pow(10.0, e));
      o << "<line x1=\"" << left << "\" y1=\"" << yv << "\" x2=\"" << left + 4 << "\" y2=\"" << yv << "\"/>\n";
    }
  o << "</g>\n<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << pw << "\" height=\"" << ph
    << "\" fill=\"none\" stroke=\"#000\"/>\n";
  for (int e = x0; e <= x1; ++e)
    o << "<text x=\"" << X(std::pow(10.0, e)) << "\" y=\"" << top + ph + 18 << "\" text-anchor=\"middle\">"
      << decade_label(e) << "</text>\n";
  for (int e = y0; e <= y1; ++e)
    o << "<text x=\"" << left - 6 << "\" y=\"" << Y(std::pow(10.0, e)) + 4 << "\" text-anchor=\"end\">"
      << decade_label(e) << "</text>\n";
  o << "<text x=\"" << left + pw / 2 << "\" y=\"" << H - 18 << "\" text-anchor=\"middle\">" << esc(x_label) << "</text>\n"
    << "<text transform=\"translate(20," << top + ph / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
       "error (dimensionless; see study.md)</text>\n";
  // Lines, markers, legend.
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const char* col = kColors[k % (sizeof kColors / sizeof *kColors)];
    const char* dash = (k / 10) % 2 ? " stroke-dasharray=\"6 3\"" : "";
    o << "<g>\n<title>" << esc(lines[k].label) << "</title>\n<polyline fill=\"none\" stroke=\"" << col
      << "\" stroke-width=\"2\"" << dash << " points=\"";
    for (const auto& [x, y] : lines[k].points) o << X(x) << "," << Y(y) << " ";
    o << "\"/>\n";
    for (const auto& [x, y] : lines[k].points)
      o << "<circle cx=\"" << X(x) << "\" cy=\"" << Y(y) << "\" r=\"4\" fill=\"" << col << "\"><title>"
        << esc(lines[k].label) << ": " << x << " s, error " << y << "</title></circle>\n";
    o << "</g>\n";
    const double ly = top + 10 + 20 * k;
    o << "<line x1=\"" << left + pw + 16 << "\" y1=\"" << ly << "\" x2=\"" << left + pw + 44 << "\" y2=\"" << ly
      << "\" stroke=\"" << col << "\" stroke-width=\"2\"" << dash << "/>\n"
      << "<circle cx=\"" << left + pw + 30 << "\" cy=\"" << ly << "\" r=\"4\" fill=\"" << col << "\"/>\n"
      << "<text x=\"" << left + pw + 52 << "\" y=\"" << ly + 4 << "\">" << esc(lines[k].label) << "</text>\n";
  }
  o << "</svg>\n";
  return o.str();
}

}  // namespace snowsph::study
