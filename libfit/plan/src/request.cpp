#include "libfit/plan/request.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "libfit/prep/classify.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/json_reader.hpp"
#include "libfit/model/paper.hpp"

namespace libfit::plan {

using nlohmann::json;
using Reader = io::JsonObjectReader;

const char* ToString(Criterion c) noexcept { return c == Criterion::kD ? "D" : "I"; }

const char* ToString(ExchangeMode m) noexcept {
  switch (m) {
    case ExchangeMode::kFedorov: return "fedorov";
    case ExchangeMode::kCoordinate: return "coordinate";
    default: return "auto";
  }
}

std::vector<double> Levels(double lo, double hi, int n) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back(n == 1 ? lo : lo + (hi - lo) * i / (n - 1));
  return v;
}

std::vector<double> Range(double from, double to, double step) {
  std::vector<double> v;
  if (!(step > 0.0) || to < from) return v;
  const long n = static_cast<long>(std::floor((to - from) / step + 1e-9));
  for (long k = 0; k <= n && k < 100000; ++k) v.push_back(from + step * static_cast<double>(k));
  return v;
}

namespace {

std::string Fmt(double d) {
  std::ostringstream s;
  s << d;
  return s.str();
}

void ReadGrid(Reader& o, GridSpec* g, double theta_lo, double theta_hi) {
  o.Nums("theta_deg", &g->theta_deg, theta_lo, theta_hi, 1, 720);
  std::vector<double> range;
  o.Nums("theta_range_deg", &range, -720.0, 720.0, 3, 3);
  if (!range.empty()) {
    if (o.Has("theta_deg")) o.Fail(o.Key("theta_range_deg"), "give theta_deg or theta_range_deg, not both");
    if (!(range[2] > 0.0) || range[1] < range[0])
      o.Fail(o.Key("theta_range_deg"), "must be [from, to, step] with to >= from and step > 0");
    g->theta_deg = Range(range[0], range[1], range[2]);
    if (g->theta_deg.size() > 720) o.Fail(o.Key("theta_range_deg"), "more than 720 directions");
    for (double t : g->theta_deg)
      if (t < theta_lo || t > theta_hi)
        o.Fail(o.Key("theta_range_deg"), "direction " + Fmt(t) + " outside the robot's theta range");
  }
  o.Nums("z_mm", &g->z_mm, -1e5, 1e5, 1, 1000);
  o.Nums("x_mm", &g->x_mm, -1e5, 1e5, 1, 1000);
  o.Nums("T_mm", &g->T_mm, -1e6, 1e6, 1, 1000);
  o.Int("z_levels", &g->z_levels, 1, 1000);
  o.Int("x_levels", &g->x_levels, 1, 1000);
}

int ApproachOf(Reader& o, const std::string& k, int def) {
  std::string v;
  o.Str(k, &v);
  if (v.empty()) return def;
  if (v == "below") return +1;
  if (v == "above") return -1;
  if (v == "any") return 0;
  o.Fail(o.Key(k), "must be \"below\", \"above\" or \"any\", got \"" + v + "\"");
}

void ReadBlock(Reader& o, BlockSpec* b) {
  o.Str("kind", &b->kind);
  static const char* kinds[] = {"paper", "general", "bending", "rail_T", "z_error", "payload", "arm"};
  bool known = false;
  for (const char* k : kinds) known = known || b->kind == k;
  if (!known) o.Fail(o.Key("kind"), "unknown block kind \"" + b->kind + "\" (paper, general, bending, rail_T, z_error, payload, arm)");
  if (b->kind == "bending") b->x_powers = {3};
  o.Ints("x_powers", &b->x_powers, 1, 8, 1, 8);
  o.Ints("z_powers", &b->z_powers, 0, 8, 1, 9);
  o.Str("theta_basis", &b->theta_basis);
  if (b->theta_basis != "fourier" && b->theta_basis != "periodic_spline" && b->theta_basis != "paper_sextic")
    o.Fail(o.Key("theta_basis"), "must be fourier, periodic_spline or paper_sextic");
  o.Int("theta_order", &b->theta_order, 0, model::kMaxBasisSize);
  o.Int("functions", &b->functions, 1, model::kMaxBasisSize);
  if (b->theta_basis == "fourier" && 2 * b->theta_order + 1 > model::kMaxBasisSize)
    o.Fail(o.Key("theta_order"), "fourier: at most 15 harmonics");
  if (b->theta_basis == "periodic_spline" && b->theta_order < 3) o.Fail(o.Key("theta_order"), "periodic_spline: at least 3 nodes");
}

}  // namespace

PlanRequest ParsePlanRequest(const json& j, const std::string& file, const std::string& base_dir,
                             const io::LocatedJson* loc) {
  PlanRequest r;
  Reader root(j, "", file, loc);
  std::string format = "deflect-plan-request/1";
  root.Str("format", &format);
  if (format != "deflect-plan-request/1") root.Fail("/format", "expected \"deflect-plan-request/1\", got \"" + format + "\"");
  std::string description;
  root.Str("description", &description);
  std::string scen;
  root.Str("scenario", &scen);
  if (!scen.empty()) {
    std::filesystem::path p(scen);
    if (p.is_relative() && !base_dir.empty()) p = std::filesystem::path(base_dir) / p;
    r.scenario_source = p.lexically_normal().string();
    r.scenario = sim::ReadScenarioFile(r.scenario_source);
  } else {
    r.scenario = sim::ParseScenario(json::object(), "<defaults>");
  }
  const sim::Robot& robot = r.scenario.robot;
  r.dwell_s = r.scenario.program.dwell_s;
  r.noise.point_um = r.scenario.tracker.noise_um;
  r.noise.point_um_per_m = r.scenario.tracker.noise_um_per_m;
  r.noise.settle_s = prep::ClassifyOptions{}.settle_s;

  if (const json* m = root.Get("model")) {
    if (m->is_string()) {
      if (m->get<std::string>() != "paper") root.Fail("/model", "must be \"paper\" or an array of blocks");
      r.model = {BlockSpec{}};
    } else if (m->is_array()) {
      r.model.clear();
      root.Array(
          "model",
          [&](Reader& o, std::size_t) {
            BlockSpec b;
            ReadBlock(o, &b);
            r.model.push_back(b);
          },
          1);
    } else {
      root.Fail("/model", "must be \"paper\" or an array of blocks");
    }
  }
  root.Sub("candidates", [&](Reader& o) { ReadGrid(o, &r.candidates, robot.theta_min_deg, robot.theta_max_deg); });
  root.Sub("envelope", [&](Reader& o) { ReadGrid(o, &r.envelope, -720.0, 720.0); });
  if (root.Get("passes") != nullptr) r.passes.clear();
  root.Array(
      "passes",
      [&](Reader& o, std::size_t) {
        PassSpec p;
        o.Num("payload_kg", &p.payload_kg, -1e4, 1e4);
        o.Int("arm_id", &p.arm_id, 0, 15);
        r.passes.push_back(p);
      },
      1);
  root.Sub("noise", [&](Reader& o) {
    o.Num("point_um", &r.noise.point_um, 0.0, 1e5);
    o.Num("point_um_per_m", &r.noise.point_um_per_m, 0.0, 1e5);
    o.Num("dwell_um", &r.noise.dwell_um, 0.0, 1e5);
    o.Num("settle_s", &r.noise.settle_s, 0.0, 1e4);
  });
  root.Num("budget_s", &r.budget_s, 0.0, 1e7);
  root.Num("target_max_sigma_um", &r.target_max_sigma_um, 0.0, 1e6);
  root.Num("dwell_s", &r.dwell_s, 0.0, 1e5);
  root.Num("pass_change_s", &r.pass_change_s, 0.0, 1e6);
  root.Sub("approach", [&](Reader& o) {
    r.approach.direction[0] = ApproachOf(o, "z", r.approach.direction[0]);
    r.approach.direction[1] = ApproachOf(o, "theta", r.approach.direction[1]);
    r.approach.direction[2] = ApproachOf(o, "x", r.approach.direction[2]);
    r.approach.direction[3] = ApproachOf(o, "T", r.approach.direction[3]);
    o.Num("overtravel_mm", &r.approach.overtravel_mm, 0.0, 1e4);
    o.Num("overtravel_deg", &r.approach.overtravel_deg, 0.0, 90.0);
  });
  std::string crit;
  root.Str("criterion", &crit);
  if (crit == "D") r.criterion = Criterion::kD;
  else if (!crit.empty() && crit != "I") root.Fail("/criterion", "must be \"I\" or \"D\"");
  std::string ex;
  root.Str("exchange", &ex);
  if (ex == "fedorov") r.exchange = ExchangeMode::kFedorov;
  else if (ex == "coordinate") r.exchange = ExchangeMode::kCoordinate;
  else if (!ex.empty() && ex != "auto") root.Fail("/exchange", "must be auto, fedorov or coordinate");
  root.Int("replicates", &r.replicates, 1, 10);
  root.Int("max_visits", &r.max_visits, 1, 1000);
  root.Int("restarts", &r.restarts, 1, 1000);
  int seed = 1;
  root.Int("seed", &seed, 0, INT_MAX);
  r.seed = static_cast<std::uint64_t>(seed);
  root.Done();
  std::string why;
  if (!r.IsValid(&why)) throw io::InputError(file, 0, 0, why);
  return r;
}

PlanRequest ReadPlanRequestFile(const std::string& path) {
  const io::LocatedJson doc = io::ParseJsonFile(path, "plan request");
  return ParsePlanRequest(doc.value(), path, std::filesystem::path(path).parent_path().string(), &doc);
}

GridSpec ResolveCandidates(const PlanRequest& r) {
  const sim::Scenario& s = r.scenario;
  GridSpec g = r.candidates;
  if (g.theta_deg.empty()) g.theta_deg = s.program.poses.empty() ? s.program.theta_deg : std::vector<double>{-90, 0, 90, 180};
  if (g.T_mm.empty()) g.T_mm = s.program.poses.empty() ? s.program.T_mm : std::vector<double>{0.0};
  // The stroke less the overtravel at the end an approach rule cannot come from.
  auto stroke = [&](int axis, double max_mm, int n) {
    const int d = r.approach.direction[axis];
    const double ot = r.approach.overtravel_mm;
    return Levels(d > 0 ? ot : 0.0, d < 0 ? max_mm - ot : max_mm, n);
  };
  if (g.z_mm.empty()) g.z_mm = stroke(0, s.robot.z_max_mm, g.z_levels);
  if (g.x_mm.empty()) g.x_mm = stroke(2, s.robot.x_max_mm, g.x_levels);
  return g;
}

GridSpec ResolveEnvelope(const PlanRequest& r) {
  const GridSpec c = ResolveCandidates(r);
  GridSpec g = r.envelope;
  if (g.theta_deg.empty()) g.theta_deg = c.theta_deg;
  if (g.T_mm.empty()) g.T_mm = c.T_mm;
  if (g.z_mm.empty()) g.z_mm = Levels(0.0, r.scenario.robot.z_max_mm, g.z_levels);
  if (g.x_mm.empty()) g.x_mm = Levels(0.0, r.scenario.robot.x_max_mm, g.x_levels);
  return g;
}

bool PlanRequest::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(dwell_s > noise.settle_s))
    return fail("dwell_s (" + Fmt(dwell_s) + " s) must exceed the settle time noise.settle_s (" + Fmt(noise.settle_s) +
                " s): a shorter dwell leaves no settled samples");
  if (passes.empty()) return fail("passes: at least one load case");
  if (model.empty()) return fail("model: at least one block");
  if (max_visits < 1 || restarts < 1 || replicates < 1) return fail("replicates, max_visits and restarts must be >= 1");
  const sim::Robot& rb = scenario.robot;
  const GridSpec c = ResolveCandidates(*this);
  const double lim_lo[4] = {0.0, rb.theta_min_deg, 0.0, 0.0}, lim_hi[4] = {rb.z_max_mm, rb.theta_max_deg, rb.x_max_mm, rb.T_max_mm};
  const std::vector<double>* lv[4] = {&c.z_mm, &c.theta_deg, &c.x_mm, &c.T_mm};
  const char* names[4] = {"z_mm", "theta_deg", "x_mm", "T_mm"};
  for (int k = 0; k < 4; ++k) {
    const double ot = k == 1 ? approach.overtravel_deg : approach.overtravel_mm;
    const double lo = lim_lo[k] + (approach.direction[k] > 0 ? ot : 0.0);
    const double hi = lim_hi[k] - (approach.direction[k] < 0 ? ot : 0.0);
    for (double v : *lv[k])
      if (v < lo - 1e-9 || v > hi + 1e-9)
        return fail("candidates " + std::string(names[k]) + " = " + Fmt(v) + " outside [" + Fmt(lo) + ", " + Fmt(hi) +
                    "] (the robot's range" + (approach.direction[k] != 0 ? ", less the approach overtravel)" : ")"));
  }
  return true;
}

model::Model BuildModel(const PlanRequest& r, const std::string& file) {
  const sim::Robot& rb = r.scenario.robot;
  const model::Model paper = model::PaperModel(rb.x_max_mm, rb.z_max_mm, model::Deltas{});
  const model::Block& paper_block = paper.blocks().front();
  model::Model m({"z_mm", "x_mm", "theta_deg"});
  auto fail = [&](const std::string& msg) -> void { throw io::InputError(file, 0, 0, msg); };
  auto powers_name = [](const std::vector<int>& p) {
    std::ostringstream s;
    s << '{';
    for (std::size_t i = 0; i < p.size(); ++i) s << (i ? "," : "") << p[i];
    s << '}';
    return s.str();
  };
  std::vector<double> payloads, arms;
  for (const PassSpec& p : r.passes) {
    if (std::find(payloads.begin(), payloads.end(), p.payload_kg) == payloads.end()) payloads.push_back(p.payload_kg);
    if (std::find(arms.begin(), arms.end(), static_cast<double>(p.arm_id)) == arms.end()) arms.push_back(p.arm_id);
  }
  for (std::size_t bi = 0; bi < r.model.size(); ++bi) {
    const BlockSpec& b = r.model[bi];
    const std::string where = "model block " + std::to_string(bi) + " (" + b.kind + "): ";
    model::Block blk;
    if (b.kind == "paper") {
      blk = paper_block;
    } else if (b.kind == "general") {
      model::Basis th;
      if (b.theta_basis == "fourier") th = model::Basis::Fourier(b.theta_order);
      else if (b.theta_basis == "periodic_spline") th = model::Basis::PeriodicSpline(b.theta_order);
      else th = model::Basis::PaperSextic();
      blk.name = "x^" + powers_name(b.x_powers) + " z^" + powers_name(b.z_powers) + " " + b.theta_basis +
                 (b.theta_basis == "paper_sextic" ? "" : std::to_string(b.theta_order));
      blk.factors = {{model::kSlotX, model::Basis::Power(b.x_powers, rb.x_max_mm)},
                     {model::kSlotZ, model::Basis::Power(b.z_powers, rb.z_max_mm)},
                     {model::kSlotTheta, th}};
    } else if (b.kind == "bending") {
      blk.name = "x^" + powers_name(b.x_powers) + " bending";
      blk.factors = {{model::kSlotX, model::Basis::Power(b.x_powers, rb.x_max_mm)}};
    } else if (b.kind == "rail_T") {
      if (!(rb.T_max_mm > 0.0)) fail(where + "the robot has no traverse (T_max_mm = 0)");
      blk.name = "rail error along T [" + std::to_string(b.functions) + "]";
      const int t = m.AddVariable("T_mm");
      blk.factors = {{t, model::Basis::Power({1}, rb.T_max_mm)}};
      if (b.functions >= 2) blk.factors.push_back({t, model::Basis::Chebyshev(b.functions, 0.0, rb.T_max_mm)});
    } else if (b.kind == "z_error") {
      blk.name = "z-axis error (independent of x) [" + std::to_string(b.functions) + "]";
      blk.factors = {{model::kSlotZ, model::Basis::Power({1}, rb.z_max_mm)}};
      if (b.functions >= 2) blk.factors.push_back({model::kSlotZ, model::Basis::Chebyshev(b.functions, 0.0, rb.z_max_mm)});
    } else if (b.kind == "payload") {
      if (payloads.size() < 2) fail(where + "needs passes with at least two payloads");
      double s = 0.0;
      for (double p : payloads) s = std::max(s, std::abs(p));
      blk = paper_block;
      blk.name = "payload scaling (payload_kg)";
      blk.factors.push_back({m.AddVariable("payload_kg"), model::Basis::Power({1}, s)});
    } else if (b.kind == "arm") {
      if (arms.size() < 2) fail(where + "needs passes with at least two arm_id values");
      std::sort(arms.begin(), arms.end());
      blk = paper_block;
      blk.name = "per-level scale (arm_id)";
      blk.factors.push_back({m.AddVariable("arm_id"), model::Basis::Indicator(std::vector<double>(arms.begin() + 1, arms.end()))});
    }
    try {
      m.AddBlock(blk);
    } catch (const std::invalid_argument& e) {
      fail(where + e.what());
    }
  }
  return m;
}

}  // namespace libfit::plan
