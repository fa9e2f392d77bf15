// deflect diff A.json B.json [--max-abs MM] [--plot MAP.png] [--json OUT.json] [--force]
// Two calibrations compared: dz_A - dz_B over the common envelope of the two
// compensation files, overall and per theta direction. Exit 1 above --max-abs.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "libfit/io/output_set.hpp"
#include "libfit/io/error.hpp"
#include "libfit/runtime/comp_file.hpp"
#include "libfit/runtime/envelope_grid.hpp"
#include "libfit/plot/figure.hpp"

namespace {

namespace io = libfit::io;
namespace rt = libfit::runtime;
namespace model = libfit::model;
using nlohmann::json;

// Grid over the common envelope (the legacy projection's density).
constexpr int kGridZ = 21, kGridX = 21, kGridThetaFull = 72, kGridChannel = 5;
constexpr long kMaxPoints = 2000000;

struct Args {
  std::string a, b, plot, json_out;
  double max_abs_mm = std::numeric_limits<double>::infinity();
  bool force = false;
};

rt::CompFile Load(const std::string& path) {
  rt::CompFile f;
  rt::LoadError e;
  if (rt::LoadCompFilePath(path, &f, &e) != rt::LoadStatus::kOk) throw io::InputError(path, e.line, e.column, e.message);
  return f;
}

// dz_A - dz_B as one model: A's blocks, then B's with its variables mapped
// onto the union and its coefficients negated.
model::Model Difference(const model::Model& a, const model::Model& b) {
  model::Model d(a.variables());
  for (const auto& blk : a.blocks()) d.AddBlock({blk.name, blk.factors, true, 0, 0});
  std::vector<int> slot(b.variables().size());
  for (std::size_t k = 0; k < slot.size(); ++k) slot[k] = d.AddVariable(b.variables()[k]);
  for (const auto& blk : b.blocks()) {
    model::Block nb{"B: " + blk.name, blk.factors, true, 0, 0};
    for (auto& f : nb.factors) f.variable = slot[static_cast<std::size_t>(f.variable)];
    d.AddBlock(nb);
  }
  std::vector<double>& c = d.coefficients();
  const auto& ca = a.coefficients();
  const auto& cb = b.coefficients();
  std::copy(ca.begin(), ca.end(), c.begin());
  for (std::size_t k = 0; k < cb.size(); ++k) c[ca.size() + k] = -cb[k];
  d.Compile();
  return d;
}

// The common range of one channel; theta as arcs (the largest common arc).
rt::ChannelRange Common(const std::string& name, const rt::ChannelRange* ra, const rt::ChannelRange* rb,
                        const Args& a) {
  if (!ra) return *rb;
  if (!rb) return *ra;
  rt::ChannelRange r{name, std::max(ra->min, rb->min), std::min(ra->max, rb->max)};
  if (name == "theta_deg") {
    if (ra->max - ra->min >= 360.0) return *rb;
    if (rb->max - rb->min >= 360.0) return *ra;
    double best = -1.0;
    for (int k = -2; k <= 2; ++k) {
      const double lo = std::max(ra->min, rb->min + 360.0 * k), hi = std::min(ra->max, rb->max + 360.0 * k);
      if (hi - lo > best) best = hi - lo, r.min = lo, r.max = hi;
    }
  }
  if (!(r.min <= r.max)) {
    char m[300];
    std::snprintf(m, sizeof m, "no common envelope in %s: %s has [%g, %g], %s has [%g, %g]", name.c_str(), a.a.c_str(),
                  ra->min, ra->max, a.b.c_str(), rb->min, rb->max);
    throw io::InputError(a.b, 0, 0, m);
  }
  return r;
}

int Run(const Args& a) {
  if (!(a.max_abs_mm > 0.0)) throw io::InputError("", 0, 0, "diff: --max-abs must be > 0 mm");
  const rt::CompFile fa = Load(a.a), fb = Load(a.b);
  const std::string& ida = fa.provenance.robot_id;
  const std::string& idb = fb.provenance.robot_id;
  const bool other_robot = !ida.empty() && !idb.empty() && ida != idb;
  if (other_robot && !a.force)
    throw io::InputError(a.b, 0, 0,
                         "robot_id '" + idb + "' differs from '" + ida + "' of " + a.a +
                             ": two robots' calibrations (give --force to compare them anyway)");
  const model::Model d = Difference(fa.model, fb.model);

  std::vector<rt::ChannelRange> env;
  for (const auto& v : d.variables())
    env.push_back(Common(v, rt::FindRange(fa.envelope, v), rt::FindRange(fb.envelope, v), a));
  rt::GridSizes sizes{kGridZ, kGridX, kGridThetaFull, kGridChannel};
  std::vector<rt::GridAxis> axes;
  std::string err;
  for (;;) {
    if (!rt::BuildGrid(d, env, sizes, &axes, &err)) throw io::InputError(a.b, 0, 0, err);
    if (rt::GridPoints(axes) <= kMaxPoints || sizes.channel <= 2) break;
    --sizes.channel;
  }
  const long n = rt::GridPoints(axes);
  const std::size_t nz = axes[model::kSlotZ].values.size(), nx = axes[model::kSlotX].values.size(),
                    nt = axes[model::kSlotTheta].values.size();
  const std::size_t ne = static_cast<std::size_t>(n) / (nz * nx * nt);  // extra-channel combinations

  // dz_A - dz_B at every grid point; index ((iz * nx + ix) * nt + it) * ne + ie (slot order, last fastest).
  std::vector<double> diff;
  diff.reserve(static_cast<std::size_t>(n));
  rt::ForEachGridPoint(axes, [&](const double* in) { diff.push_back(d.Evaluate(in)); });
  auto at = [&](std::size_t iz, std::size_t ix, std::size_t it, std::size_t ie) {
    return diff[((iz * nx + ix) * nt + it) * ne + ie];
  };
  double mx = -1.0, ss = 0.0, sum = 0.0;
  std::size_t worst = 0;
  std::vector<double> th_max(nt, 0.0), th_ss(nt, 0.0);
  for (std::size_t k = 0; k < diff.size(); ++k) {
    const double v = diff[k];
    if (!std::isfinite(v)) throw io::InputError(a.a, 0, 0, "dz is not finite inside the common envelope");
    ss += v * v, sum += v;
    if (std::abs(v) > mx) mx = std::abs(v), worst = k;
    const std::size_t it = (k / ne) % nt;
    th_max[it] = std::max(th_max[it], std::abs(v));
    th_ss[it] += v * v;
  }
  const double rms = std::sqrt(ss / static_cast<double>(n)), mean = sum / static_cast<double>(n);
  // Inputs of the worst point.
  std::vector<double> at_worst(axes.size());
  {
    std::size_t k = worst;
    for (std::size_t s = axes.size(); s-- > 0;) {
      const std::size_t m = axes[s].values.size();
      at_worst[s] = axes[s].values[k % m];
      k /= m;
    }
  }
  const bool pass = mx <= a.max_abs_mm;

  // Text report.
  std::printf("diff %s - %s: dz_A - dz_B over the common envelope (%ld grid points)\n", a.a.c_str(), a.b.c_str(), n);
  if (other_robot) std::printf("  warning: robot_id '%s' vs '%s' (--force)\n", ida.c_str(), idb.c_str());
  for (std::size_t s = 0; s < axes.size(); ++s)
    std::printf("  %-12s [%g, %g], %zu points\n", d.variables()[s].c_str(), env[s].min, env[s].max, axes[s].values.size());
  std::printf("  max |dz_A - dz_B| %.4f mm at", mx);
  for (std::size_t s = 0; s < axes.size(); ++s) std::printf(" %s = %g", d.variables()[s].c_str(), at_worst[s]);
  std::printf("\n  rms %.4f mm, mean (A - B) %.4f mm\n", rms, mean);
  std::printf("  per theta direction: theta_deg  max |.| (mm)  rms (mm)\n");
  json per = json::array();
  const double per_n = static_cast<double>(nz * nx * ne);
  for (std::size_t it = 0; it < nt; ++it) {
    const double r = std::sqrt(th_ss[it] / per_n);
    std::printf("    %9.2f  %12.4f  %8.4f\n", axes[model::kSlotTheta].values[it], th_max[it], r);
    per.push_back({{"theta_deg", axes[model::kSlotTheta].values[it]}, {"max_abs_mm", th_max[it]}, {"rms_mm", r}});
  }
  if (std::isfinite(a.max_abs_mm)) std::printf("  gate max <= %.4f mm: %s\n", a.max_abs_mm, pass ? "pass" : "FAIL");

  io::OutputSet outputs;  // JSON and PNG, committed together
  outputs.AddInput(a.a);
  outputs.AddInput(a.b);
  if (!a.json_out.empty()) outputs.Reserve(a.json_out);
  if (!a.plot.empty()) outputs.Reserve(a.plot);
  if (!a.json_out.empty()) {
    json envj = json::array(), worst_j = json::object();
    for (std::size_t s = 0; s < axes.size(); ++s) {
      envj.push_back({{"name", d.variables()[s]}, {"min", env[s].min}, {"max", env[s].max},
                      {"points", axes[s].values.size()}});
      worst_j[d.variables()[s]] = at_worst[s];
    }
    const json j = {{"format", "deflect-diff/1"},
                    {"a", {{"path", a.a}, {"robot_id", ida}}},
                    {"b", {{"path", a.b}, {"robot_id", idb}}},
                    {"forced", other_robot},
                    {"envelope", envj},
                    {"grid_points", n},
                    {"max_abs_mm", mx},
                    {"rms_mm", rms},
                    {"mean_mm", mean},
                    {"at_max", worst_j},
                    {"per_theta", per},
                    {"gate", {{"max_abs_mm", std::isfinite(a.max_abs_mm) ? json(a.max_abs_mm) : json()}, {"pass", pass}}}};
    outputs.Add(a.json_out) << j.dump(1) << "\n";
  }
  if (!a.plot.empty()) {
    namespace plt = libfit::plot;
    plt::Figure fig(1400, 1000, 2, 2);
    fig.set_title("dz_A - dz_B: " + a.a + " - " + a.b);
    const auto& zv = axes[model::kSlotZ].values;
    const auto& xv = axes[model::kSlotX].values;
    const auto& tv = axes[model::kSlotTheta].values;
    const std::size_t it_worst = (worst / ne) % nt;
    plt::Grid xz{xv.front(), xv.back(), zv.front(), zv.back(), static_cast<int>(nx), static_cast<int>(nz), {}};
    plt::Grid xz_signed = xz;
    for (std::size_t iz = 0; iz < nz; ++iz)
      for (std::size_t ix = 0; ix < nx; ++ix) {
        double m = 0.0, sgn = 0.0;
        for (std::size_t it = 0; it < nt; ++it)
          for (std::size_t ie = 0; ie < ne; ++ie) m = std::max(m, std::abs(at(iz, ix, it, ie)));
        for (std::size_t ie = 0; ie < ne; ++ie) {
          const double v = at(iz, ix, it_worst, ie);
          if (std::abs(v) >= std::abs(sgn)) sgn = v;
        }
        xz.values.push_back(m);
        xz_signed.values.push_back(sgn);
      }
    plt::Grid tx{tv.front(), tv.back(), xv.front(), xv.back(), static_cast<int>(nt), static_cast<int>(nx), {}};
    for (std::size_t ix = 0; ix < nx; ++ix)
      for (std::size_t it = 0; it < nt; ++it) {
        double m = 0.0;
        for (std::size_t iz = 0; iz < nz; ++iz)
          for (std::size_t ie = 0; ie < ne; ++ie) m = std::max(m, std::abs(at(iz, ix, it, ie)));
        tx.values.push_back(m);
      }
    auto map = [&](plt::Axes& ax, const plt::Grid& g, const std::string& label, plt::Colormap cm) {
      if (g.nx < 2 || g.ny < 2) {
        ax.note("the common envelope is a line here: no map");
        return;
      }
      plt::HeatmapOptions o;
      o.colorbar_label = label;
      o.colormap = cm;
      ax.heatmap(g, o);
    };
    {
      plt::Axes& ax = fig.axes(0, 0);
      map(ax, xz, "max |dz_A - dz_B| (mm)", plt::Colormap::kInferno);
      ax.set_title("max over theta" + std::string(ne > 1 ? " and channels" : ""));
      ax.set_xlabel("x, arm stroke (mm)");
      ax.set_ylabel("z (mm)");
    }
    {
      plt::Axes& ax = fig.axes(0, 1);
      map(ax, tx, "max |dz_A - dz_B| (mm)", plt::Colormap::kInferno);
      ax.set_title("max over z" + std::string(ne > 1 ? " and channels" : ""));
      ax.set_xlabel("theta (deg)");
      ax.set_ylabel("x, arm stroke (mm)");
    }
    {
      plt::Axes& ax = fig.axes(1, 0);
      std::vector<double> r(nt);
      for (std::size_t it = 0; it < nt; ++it) r[it] = std::sqrt(th_ss[it] / per_n);
      plt::Style sm, sr;
      sm.marker = plt::Marker::kCircle;
      sr.marker = plt::Marker::kSquare;
      ax.line(tv, th_max, "max |.|", sm);
      ax.line(tv, r, "rms", sr);
      if (std::isfinite(a.max_abs_mm)) {
        plt::Style gs;
        gs.color = plt::Color{200, 40, 40};
        gs.dashed = true;
        gs.line_width_px = 1.5;
        ax.hline(a.max_abs_mm, gs);
      }
      ax.set_title("per theta direction");
      ax.set_xlabel("theta (deg)");
      ax.set_ylabel("|dz_A - dz_B| (mm)");
    }
    {
      plt::Axes& ax = fig.axes(1, 1);
      char t[96];
      std::snprintf(t, sizeof t, "dz_A - dz_B at theta = %.1f deg (worst direction)", tv[it_worst]);
      map(ax, xz_signed, "dz_A - dz_B (mm)", plt::Colormap::kViridis);
      ax.set_title(t);
      ax.set_xlabel("x, arm stroke (mm)");
      ax.set_ylabel("z (mm)");
    }
    const std::vector<unsigned char> png = fig.EncodePng();
    outputs.Add(a.plot).write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  }
  outputs.Commit();
  return pass ? deflect::kExitOk : deflect::kExitGateFailed;
}

}  // namespace

DEFLECT_COMMAND("diff", "Compare two compensation files: dz difference over their common envelope", [](CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("a", a->a, "Compensation file A (COMP.json)")->required()->check(CLI::ExistingFile);
  sub.add_option("b", a->b, "Compensation file B (COMP.json)")->required()->check(CLI::ExistingFile);
  sub.add_option("--max-abs", a->max_abs_mm, "Gate: max |dz_A - dz_B| (mm); exit 1 above");
  sub.add_option("--plot", a->plot, "PNG map of |dz_A - dz_B|");
  sub.add_option("--json", a->json_out, "Also write the figures as JSON");
  sub.add_flag("--force", a->force, "Compare two robots' files (robot_id differs)");
  return std::function<int()>([a] { return Run(*a); });
});
