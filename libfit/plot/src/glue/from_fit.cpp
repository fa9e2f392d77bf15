#include "libfit/plot/from_fit.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>

#include <filesystem>
#include <system_error>

#include "libfit/io/output_set.hpp"
#include "libfit/io/error.hpp"
#include "libfit/model/basis.hpp"
#include "libfit/plot/report_html.hpp"

namespace libfit::plot {

namespace {

double Wrap360(double deg) {
  double w = std::fmod(deg, 360.0);
  if (w < 0) w += 360.0;
  return w >= 360.0 ? 0.0 : w;
}

double AngleDiff(double a, double b) {
  const double d = std::fabs(Wrap360(a) - Wrap360(b));
  return std::min(d, 360.0 - d);
}

double Median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return std::nan("");
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

BinnedProfile MakeProfile(const fit::BinnedResidual& b) {
  BinnedProfile p;
  p.categorical = b.per_level;
  for (const fit::ResidualBin& bin : b.bins) {
    if (bin.n < 2) continue;
    p.center.push_back(bin.center);
    p.mean.push_back(bin.mean_mm);
    p.lo.push_back(bin.mean_mm - 2.0 * bin.se_mm);
    p.hi.push_back(bin.mean_mm + 2.0 * bin.se_mm);
    p.count.push_back(bin.n);
  }
  return p;
}

FitPlotData MakeFitPlotData(const fit::FitProblem& problem, const fit::FitResult& baseline,
                            const fit::FitResult& final_fit, const FitPlotOptions& opt, std::string* notes) {
  FitPlotData d;
  d.title = opt.title;
  std::string why;
  const int G = problem.num_groups();
  std::vector<int> used;
  for (int g = 0; g < G; ++g) {
    if (g >= static_cast<int>(baseline.residuals.size())) break;
    const auto& r = baseline.residuals[static_cast<std::size_t>(g)];
    if (r.active && r.has_pose) used.push_back(g);
  }
  // Per FitProblem group (NaN: not used), for the binned profiles.
  std::vector<double> before_mm(static_cast<std::size_t>(G), std::nan("")), after_mm = before_mm;
  for (int g : used) {
    d.residual_before_mm.push_back(baseline.residuals[static_cast<std::size_t>(g)].vertical_mm);
    const bool ok = g < static_cast<int>(final_fit.residuals.size()) && final_fit.residuals[static_cast<std::size_t>(g)].has_pose;
    d.residual_after_mm.push_back(ok ? final_fit.residuals[static_cast<std::size_t>(g)].vertical_mm : std::nan(""));
    before_mm[static_cast<std::size_t>(g)] = d.residual_before_mm.back();
    after_mm[static_cast<std::size_t>(g)] = d.residual_after_mm.back();
  }

  // Channels: the model variables, then what the diagnosis flagged.
  auto add_channel = [&](const std::string& name, bool model_var, const std::string& reason) {
    const int c = problem.FindChannel(name);
    if (c < 0) {
      why += "channel " + name + " not in the data, not plotted\n";
      return;
    }
    for (const auto& ch : d.channels)
      if (ch.name == name) return;
    ChannelData ch;
    ch.name = name;
    ch.model_variable = model_var;
    ch.reason = reason;
    double lo = INFINITY, hi = -INFINITY;
    const bool theta = name == "theta_deg";  // wrapped as the bins are
    for (int g : used) {
      const double v = theta ? model::WrapDeg(problem.channel(g, c)) : problem.channel(g, c);
      ch.values.push_back(v);
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    }
    if (model_var && !(hi > lo)) return;  // a constant axis says nothing
    ch.before = MakeProfile(fit::BinResidual(problem, before_mm, c, opt.max_bins));
    ch.after = MakeProfile(fit::BinResidual(problem, after_mm, c, opt.max_bins));
    d.channels.push_back(std::move(ch));
  };
  for (const char* v : {"x_mm", "z_mm", "theta_deg", "T_mm"})
    if (problem.FindChannel(v) >= 0) add_channel(v, true, "");
  for (const auto& f : opt.flagged) add_channel(f.name, false, f.reason);

  // dz surfaces at the most measured theta directions.
  std::vector<std::pair<double, int>> dirs;  // (theta, count)
  for (int g : used) {
    const double th = Wrap360(problem.groups[static_cast<std::size_t>(g)].theta_deg);
    auto it = std::find_if(dirs.begin(), dirs.end(),
                           [&](const auto& p) { return AngleDiff(p.first, th) <= opt.direction_tol_deg; });
    if (it == dirs.end())
      dirs.emplace_back(th, 1);
    else
      ++it->second;
  }
  std::stable_sort(dirs.begin(), dirs.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  if (static_cast<int>(dirs.size()) > opt.max_directions) {
    why += std::to_string(dirs.size()) + " theta directions measured, the " + std::to_string(opt.max_directions) +
           " most measured plotted\n";
    dirs.resize(static_cast<std::size_t>(std::max(0, opt.max_directions)));
  }
  std::sort(dirs.begin(), dirs.end());
  double xlo = INFINITY, xhi = -INFINITY, zlo = INFINITY, zhi = -INFINITY;
  for (int g : used) {
    const auto& gr = problem.groups[static_cast<std::size_t>(g)];
    xlo = std::min(xlo, gr.x_mm);
    xhi = std::max(xhi, gr.x_mm);
    zlo = std::min(zlo, gr.z_mm);
    zhi = std::max(zhi, gr.z_mm);
  }
  const model::Model& m = final_fit.model;
  if (!used.empty() && m.num_variables() >= 3) {
    if (!(xhi > xlo)) std::tie(xlo, xhi) = std::pair{xlo - 1.0, xhi + 1.0};
    if (!(zhi > zlo)) std::tie(zlo, zhi) = std::pair{zlo - 1.0, zhi + 1.0};
    // Other model inputs held at their median over the groups.
    std::vector<double> base(static_cast<std::size_t>(m.num_variables()), std::nan(""));
    std::string held;
    for (int k = 3; k < m.num_variables(); ++k) {
      const std::string& name = m.variables()[static_cast<std::size_t>(k)];
      const int c = problem.FindChannel(name);
      std::vector<double> v;
      if (c >= 0)
        for (int g : used) v.push_back(problem.channel(g, c));
      base[static_cast<std::size_t>(k)] = Median(v);
      char b[96];
      std::snprintf(b, sizeof b, "%s%s = %.4g", held.empty() ? "" : ", ", name.c_str(), base[static_cast<std::size_t>(k)]);
      held += b;
    }
    const int nx = std::max(2, opt.grid_x), nz = std::max(2, opt.grid_z);
    for (const auto& [th, count] : dirs) {
      DzSurface s;
      s.theta_deg = th;
      s.held_at = held.empty() ? "" : "held at " + held;
      s.dz_mm = Grid{xlo, xhi, zlo, zhi, nx, nz, {}};
      s.sigma_mm = s.dz_mm;
      std::vector<double> in = base;
      in[model::kSlotTheta] = th;
      for (int j = 0; j < nz; ++j)
        for (int i = 0; i < nx; ++i) {
          in[model::kSlotX] = xlo + (xhi - xlo) * i / (nx - 1);
          in[model::kSlotZ] = zlo + (zhi - zlo) * j / (nz - 1);
          s.dz_mm.values.push_back(final_fit.Dz(in.data()));
          s.sigma_mm.values.push_back(final_fit.DzSigma(in.data()));
        }
      for (int g : used) {
        const auto& gr = problem.groups[static_cast<std::size_t>(g)];
        if (AngleDiff(gr.theta_deg, th) <= opt.direction_tol_deg) {
          s.sample_x_mm.push_back(gr.x_mm);
          s.sample_z_mm.push_back(gr.z_mm);
        }
      }
      d.surfaces.push_back(std::move(s));
    }
  }

  // Registration residuals per station (final fit).
  for (std::size_t s = 0; s < problem.stations.size(); ++s) {
    StationResidualData st;
    st.name = problem.stations[s].label;
    for (int g = 0; g < G && g < static_cast<int>(final_fit.residuals.size()); ++g) {
      const auto& gr = problem.groups[static_cast<std::size_t>(g)];
      const auto& r = final_fit.residuals[static_cast<std::size_t>(g)];
      if (gr.station != static_cast<int>(s) || !r.active || !r.has_pose) continue;
      st.dx_mm.push_back(r.r_tracker_mm.x());
      st.dy_mm.push_back(r.r_tracker_mm.y());
      st.dz_mm.push_back(r.r_tracker_mm.z());
    }
    if (!st.dx_mm.empty()) d.stations.push_back(std::move(st));
  }
  if (notes) *notes = why;
  return d;
}

FitVisuals::FitVisuals(const FitVisualsRequest& r, io::OutputSet& out) {
  if (!r.problem || !r.baseline) throw std::invalid_argument("FitVisuals: problem and baseline are required");
  FitPlotData d = MakeFitPlotData(*r.problem, *r.baseline, r.final_fit ? *r.final_fit : *r.baseline, r.options, &notes_);
  if (!r.final_fit) d.residual_after_mm.clear();  // one model: no before/after pair
  const std::vector<RenderedPlot> plots = RenderFitPlots(d);
  if (!r.plots_dir.empty()) {
    out.AddDirectory(r.plots_dir);
    for (const auto& p : plots) {
      out.Add((std::filesystem::path(r.plots_dir) / p.info.file).string())
          .write(reinterpret_cast<const char*>(p.png.data()), static_cast<std::streamsize>(p.png.size()));
      files_.push_back(p.info);
    }
  }
  if (!r.html_path.empty()) {
    const nlohmann::json empty = nlohmann::json::object();
    out.Add(r.html_path) << RenderFitReportHtml(r.report ? *r.report : empty, r.text_report, plots,
                                                r.options.title.empty()
                                                    ? "Static deflection calibration report"
                                                    : "Static deflection calibration report: " + r.options.title);
  }
}

void AddFlagged(const std::string& effect, const std::vector<std::string>& channels,
                std::vector<FlaggedChannel>* flagged) {
  for (const std::string& ch : channels) {
    auto it = std::find_if(flagged->begin(), flagged->end(), [&](const FlaggedChannel& f) { return f.name == ch; });
    if (it == flagged->end())
      flagged->push_back({ch, effect});
    else if (!effect.empty())
      it->reason += ", " + effect;
  }
}

}  // namespace libfit::plot
