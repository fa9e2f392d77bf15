#include "libfit/plot/fit_plots.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "libfit/io/output_set.hpp"
#include "libfit/io/error.hpp"
#include "libfit/plot/labels.hpp"
#include "libfit/plot/number_format.hpp"

namespace libfit::plot {

namespace {

constexpr Color kBefore{31, 119, 180};  // baseline: blue
constexpr Color kAfter{255, 127, 14};   // final: orange

std::string Fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

double Rms(const std::vector<double>& v, std::size_t* n_out = nullptr) {
  double s = 0;
  std::size_t n = 0;
  for (double x : v)
    if (std::isfinite(x)) {
      s += x * x;
      ++n;
    }
  if (n_out) *n_out = n;
  return n ? std::sqrt(s / n) : std::nan("");
}

std::string Prefixed(const std::string& title, const std::string& s) { return title.empty() ? s : title + ": " + s; }

void AddProfile(Axes& ax, const std::vector<double>& x, const std::vector<double>& r, const BinnedProfile& p,
                const Color& c, const std::string& name) {
  Style cloud;
  cloud.color = c;
  cloud.marker = Marker::kCircle;
  cloud.marker_size_px = 2.5;
  cloud.alpha = 0.3;
  ax.scatter(x, r, "", cloud);
  if (p.center.empty()) return;
  Style band;
  band.color = c;
  Style mean;
  mean.color = c;
  mean.marker = Marker::kCircle;
  mean.marker_size_px = 4;
  if (p.categorical) {
    band.line_width_px = 2;
    ax.errorbars(p.center, p.lo, p.hi, "", band);
  } else {
    ax.band(p.center, p.lo, p.hi, "", band);
  }
  ax.line(p.center, p.mean, name + ": binned mean +- 2 s.e.", mean);
}

RenderedPlot Finish(Figure& fig, PlotFile info) {
  RenderedPlot out;
  out.png = fig.EncodePng();
  info.skipped_points = fig.skipped_points();
  out.info = std::move(info);
  return out;
}

RenderedPlot ResidualVsChannel(const FitPlotData& d, const ChannelData& ch, int w, int h) {
  Figure fig(w, h);
  Axes& ax = fig.axes();
  ax.hline(0.0, Style{.color = Color{90, 90, 90}, .line_width_px = 1});
  const bool has_after = std::any_of(d.residual_after_mm.begin(), d.residual_after_mm.end(),
                                     [](double v) { return std::isfinite(v); });
  AddProfile(ax, ch.values, d.residual_before_mm, ch.before, kBefore, "baseline (paper model)");
  if (has_after) AddProfile(ax, ch.values, d.residual_after_mm, ch.after, kAfter, "final model");
  std::string title = Prefixed(d.title, "residual vs " + ch.name);
  if (!ch.reason.empty()) title += " (flagged: " + ch.reason + ")";
  ax.set_title(title);
  ax.set_xlabel(ChannelLabel(ch.name));
  ax.set_ylabel("vertical residual, measured - model (mm)");
  std::size_t n = 0;
  const double rb = Rms(d.residual_before_mm, &n);
  std::string note = "groups: " + std::to_string(n) + "\nbaseline rms " + fmt::Mm(rb) + " mm";
  if (has_after) note += "\nfinal rms " + fmt::Mm(Rms(d.residual_after_mm)) + " mm";
  ax.note(note);
  PlotFile info{"residual_" + SafeFileName(ch.name) + ".png", title,
                "Vertical residual of each dwell group against " + ch.name +
                    (ch.model_variable ? " (a model variable)" : " (a channel the diagnosis flagged)") +
                    "; lines are the diagnosis's binned means with a band of +- 2 standard errors, dwell groups as the units.",
                0,
                ch.model_variable
                    ? "Look for a flat final line inside its band around zero: a trend or a step that remains is "
                      "an effect of " + ch.name + " the model does not hold."
                    : "Look for the trend against " + ch.name + " in the baseline residual and a flat final line: "
                      "the added effect took it up."};
  return Finish(fig, std::move(info));
}

// Robust common range of two samples: 0.5 .. 99.5 % quantiles, widened 10 %.
std::pair<double, double> RobustRange(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> v;
  for (double x : a)
    if (std::isfinite(x)) v.push_back(x);
  for (double x : b)
    if (std::isfinite(x)) v.push_back(x);
  if (v.empty()) return {-1.0, 1.0};
  std::sort(v.begin(), v.end());
  const auto q = [&](double p) { return v[static_cast<std::size_t>(std::lround(p * (v.size() - 1)))]; };
  double lo = q(0.005), hi = q(0.995);
  const double m = std::max(std::fabs(lo), std::fabs(hi));
  lo = -m;  // symmetric about zero: residuals are read against 0
  hi = m;
  if (!(hi > lo)) return {lo - 1e-3, hi + 1e-3};
  return {lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo)};
}

RenderedPlot Histogram(const FitPlotData& d, int w, int h) {
  Figure fig(w, h);
  Axes& ax = fig.axes();
  const auto [lo, hi] = RobustRange(d.residual_before_mm, d.residual_after_mm);
  std::size_t nb = 0, na = 0;
  const double rb = Rms(d.residual_before_mm, &nb), ra = Rms(d.residual_after_mm, &na);
  const int bins = static_cast<int>(std::clamp<std::size_t>(std::max(nb, na) / 8, 10, 60));
  Style sb;
  sb.color = kBefore;
  Style sa;
  sa.color = kAfter;
  const HistogramCounts hb = ax.histogram(d.residual_before_mm, bins, lo, hi, "baseline (paper), rms " + fmt::Mm(rb) + " mm", sb);
  std::size_t out = hb.below + hb.above;
  if (na) {
    const HistogramCounts ha = ax.histogram(d.residual_after_mm, bins, lo, hi, "final, rms " + fmt::Mm(ra) + " mm", sa);
    out += ha.below + ha.above;
  }
  ax.vline(0.0, Style{.color = Color{90, 90, 90}, .line_width_px = 1, .dashed = true});
  const std::string title = Prefixed(d.title, na ? "residual histogram, before and after" : "residual histogram");
  ax.set_title(title);
  ax.set_xlabel("vertical residual, measured - model (mm)");
  ax.set_ylabel("dwell groups");
  if (out) ax.note(std::to_string(out) + " value(s) outside the range shown");
  PlotFile info{"residual_histogram.png", title,
                na ? "Distribution of the vertical residual per dwell group for the paper's baseline model and the "
                     "final model with the effects the diagnosis added."
                   : "Distribution of the vertical residual per dwell group of the fitted model.",
                0,
                "Look for a narrow peak centred on zero; long tails or a second peak mean outliers or a machine state "
                "the model does not know."};
  return Finish(fig, std::move(info));
}

bool AnyFinite(const Grid& g) {
  return std::any_of(g.values.begin(), g.values.end(), [](double v) { return std::isfinite(v); });
}

RenderedPlot Surface(const FitPlotData& d, const DzSurface& s, int w, int h) {
  Figure fig(w, h, 2, 2);
  const std::string th = Fmt("%.1f", s.theta_deg);
  fig.set_title(Prefixed(d.title, "dz surface at theta = " + th + " deg" + (s.held_at.empty() ? "" : ", " + s.held_at)));
  Style black;
  black.color = Color{20, 20, 20};
  black.marker = Marker::kCircle;
  black.marker_size_px = 3.5;
  Style white = black;
  white.color = Color{255, 255, 255};
  white.marker_size_px = 2.0;
  {
    Axes& ax = fig.axes(0, 0);
    HeatmapOptions o;
    o.colorbar_label = "dz (mm)";
    ax.heatmap(s.dz_mm, o);
    ax.scatter(s.sample_x_mm, s.sample_z_mm, "", black);
    ax.scatter(s.sample_x_mm, s.sample_z_mm, "", white);
    ax.set_title("predicted sag dz");
    ax.set_xlabel("x, arm stroke (mm)");
    ax.set_ylabel("z (mm)");
  }
  const bool has_sigma = s.sigma_mm.nx >= 2 && AnyFinite(s.sigma_mm);
  {
    Axes& ax = fig.axes(0, 1);
    if (has_sigma) {
      Grid two = s.sigma_mm;
      for (double& v : two.values) v *= 2.0;
      HeatmapOptions o;
      o.colormap = Colormap::kInferno;
      o.colorbar_label = "2 sigma (mm)";
      ax.heatmap(two, o);
      ax.scatter(s.sample_x_mm, s.sample_z_mm, "", black);
      ax.scatter(s.sample_x_mm, s.sample_z_mm, "", white);
    } else {
      ax.set_xlim(s.dz_mm.x0, s.dz_mm.x1);
      ax.set_ylim(s.dz_mm.y0, s.dz_mm.y1);
      ax.note("no covariance: uncertainty not available");
    }
    ax.set_title("predicted uncertainty (2 sigma), dots: measured poses");
    ax.set_xlabel("x, arm stroke (mm)");
    ax.set_ylabel("z (mm)");
  }
  {
    Axes& ax = fig.axes(1, 0, 1, 2);
    const Grid& g = s.dz_mm;
    const int rows[3] = {0, (g.ny - 1) / 2, g.ny - 1};
    for (int k = 0; k < 3; ++k) {
      const int j = rows[k];
      if (k > 0 && j == rows[k - 1]) continue;
      std::vector<double> x(g.nx), v(g.nx), lo(g.nx), hi(g.nx);
      for (int i = 0; i < g.nx; ++i) {
        x[i] = g.x0 + (g.x1 - g.x0) * i / (g.nx - 1);
        v[i] = g.values[static_cast<std::size_t>(j) * g.nx + i];
        const double sd = has_sigma ? s.sigma_mm.values[static_cast<std::size_t>(j) * g.nx + i] : std::nan("");
        lo[i] = v[i] - 2 * sd;
        hi[i] = v[i] + 2 * sd;
      }
      const double z = g.y0 + (g.y1 - g.y0) * j / (g.ny - 1);
      Style st;
      st.color = PaletteColor(k);
      if (has_sigma) ax.band(x, lo, hi, "", st);
      ax.line(x, v, "z = " + Fmt("%.0f", z) + " mm" + (has_sigma ? " (+- 2 sigma)" : ""), st);
    }
    ax.set_title("dz vs x at three heights");
    ax.set_xlabel("x, arm stroke (mm)");
    ax.set_ylabel("dz, sag (mm)");
    ax.set_legend(LegendLoc::kUpperLeft);
  }
  PlotFile info{"dz_surface_theta_" + SafeFileName(th) + ".png", "dz surface at theta = " + th + " deg",
                "Predicted sag dz(z, x) of the final model at theta = " + th +
                    " deg with its predicted uncertainty (2 sigma from the parameter covariance); dots are the "
                    "measured poses at this direction.",
                0,
                "Look for a smooth surface with a narrow band where the dots are; a wide band marks poses the program "
                "did not visit, where the compensation extrapolates."};
  return Finish(fig, std::move(info));
}

RenderedPlot Stations(const FitPlotData& d, int w, int h) {
  Figure fig(w, h, 1, 2);
  const std::string title = Prefixed(d.title, "registration residuals per tracker station");
  fig.set_title(title);
  const std::size_t n = d.stations.size();
  std::vector<double> pos(n);
  std::vector<std::string> labels(n);
  const bool short_labels = n > 4;
  std::string legend;
  for (std::size_t i = 0; i < n; ++i) {
    pos[i] = static_cast<double>(i);
    labels[i] = short_labels ? std::to_string(i + 1) : d.stations[i].name;
    if (short_labels) {
      if (!legend.empty()) legend += '\n';
      legend += labels[i];
      legend += ": ";
      legend += d.stations[i].name;
    }
  }
  {
    Axes& ax = fig.axes(0, 0);
    const char* comp[3] = {"dX", "dY", "dZ"};
    for (int c = 0; c < 3; ++c) {
      std::vector<double> x(n), rms(n);
      for (std::size_t i = 0; i < n; ++i) {
        const auto& v = c == 0 ? d.stations[i].dx_mm : c == 1 ? d.stations[i].dy_mm : d.stations[i].dz_mm;
        x[i] = pos[i] + (c - 1) * 0.26;
        rms[i] = Rms(v);
      }
      Style st;
      st.color = PaletteColor(c);
      ax.bars(x, rms, 0.24, std::string("rms ") + comp[c], st);
    }
    ax.set_xticks(pos, labels);
    ax.set_xlim(-0.6, n - 0.4);
    ax.set_title("rms per component (tracker frame)");
    ax.set_xlabel("station");
    ax.set_ylabel("rms residual (mm)");
    ax.set_legend(LegendLoc::kUpperRight);
  }
  {
    Axes& ax = fig.axes(0, 1);
    double k = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto& s = d.stations[i];
      std::vector<double> idx, norm;
      for (std::size_t g = 0; g < s.dx_mm.size(); ++g) {
        idx.push_back(k++);
        norm.push_back(std::sqrt(s.dx_mm[g] * s.dx_mm[g] + s.dy_mm[g] * s.dy_mm[g] + s.dz_mm[g] * s.dz_mm[g]));
      }
      Style st;
      st.color = PaletteColor(static_cast<int>(i) + 3);
      st.marker_size_px = 3;
      ax.scatter(idx, norm, short_labels ? std::to_string(i + 1) : s.name, st);
    }
    ax.set_title("3-D residual per dwell group");
    ax.set_xlabel("dwell group (numbered station by station)");
    ax.set_ylabel("|measured - predicted| (mm)");
    if (short_labels) ax.note(legend);
  }
  PlotFile info{"registration_stations.png", title,
                "Residuals of the joint registration per tracker station: rms of each tracker-frame component and the "
                "3-D residual of every dwell group.",
                0,
                "Look for every station at a similar level near the noise; one station well above the others "
                "moved or was set up badly during its session."};
  return Finish(fig, std::move(info));
}

}  // namespace

std::string SafeFileName(const std::string& s) {
  std::string out;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_' || c == '.';
    out += ok ? c : '_';
  }
  return out.empty() ? "_" : out;
}

std::vector<RenderedPlot> RenderFitPlots(const FitPlotData& data, int w, int h) {
  std::vector<RenderedPlot> out;
  if (!data.residual_after_mm.empty() && data.residual_after_mm.size() != data.residual_before_mm.size())
    throw std::invalid_argument("libfit::plot::RenderFitPlots: residual_after_mm has a different length");
  for (const auto& ch : data.channels) {
    if (ch.values.size() != data.residual_before_mm.size())
      throw std::invalid_argument("libfit::plot::RenderFitPlots: channel " + ch.name + " has a different length");
    out.push_back(ResidualVsChannel(data, ch, w, h));
  }
  if (!data.residual_before_mm.empty()) out.push_back(Histogram(data, w, h));
  for (const auto& s : data.surfaces) out.push_back(Surface(data, s, w, h));
  if (!data.stations.empty()) out.push_back(Stations(data, w, h));
  return out;
}

void WritePlots(const std::vector<RenderedPlot>& plots, const std::string& dir) {
  io::OutputSet out;
  out.AddDirectory(dir);
  for (const auto& p : plots)
    out.Add((std::filesystem::path(dir) / p.info.file).string())
        .write(reinterpret_cast<const char*>(p.png.data()), static_cast<std::streamsize>(p.png.size()));
  out.Commit();
}

std::vector<PlotFile> WriteFitPlots(const FitPlotData& data, const std::string& dir) {
  const auto plots = RenderFitPlots(data);
  WritePlots(plots, dir);
  std::vector<PlotFile> files;
  for (const auto& p : plots) files.push_back(p.info);
  return files;
}

}  // namespace libfit::plot
