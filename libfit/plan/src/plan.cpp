#include "libfit/plan/plan.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>

#include "libfit/io/error.hpp"
#include "libfit/io/progress.hpp"
#include "libfit/sim/motion.hpp"
#include "libfit/sim/random.hpp"

namespace libfit::plan {

using nlohmann::json;

const char* ToString(PlanStatus s) noexcept {
  switch (s) {
    case PlanStatus::kBudgetTooSmall: return "budget_too_small";
    case PlanStatus::kNotIdentifiable: return "not_identifiable";
    default: return "ok";
  }
}

namespace {

std::string Fmt(double v, int prec = 1) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(prec) << v;
  return s.str();
}

// The design's dwells, every one `replicates` times.
std::vector<Pose> PosesOf(const Candidates& c, const std::vector<int>& design, int replicates) {
  std::vector<Pose> p;
  for (int k = 0; k < replicates; ++k)
    for (int d : design) p.push_back(c.poses[static_cast<std::size_t>(d)]);
  return p;
}

sim::Scenario ProgramOf(const PlanRequest& r, const Route& route) {
  sim::Scenario s = r.scenario;
  s.program.sweeps.clear();
  s.program.dwell_s = r.dwell_s;
  s.program.poses = route.stops;
  return s;
}

// The design adapted to n dwells: extra random candidates, or the first n.
std::vector<int> Resize(std::vector<int> d, int n, int C, int max_visits, sim::Rng* rng) {
  if (static_cast<int>(d.size()) > n) d.resize(static_cast<std::size_t>(n));
  std::vector<int> visits(static_cast<std::size_t>(C), 0);
  for (int k : d) ++visits[static_cast<std::size_t>(k)];
  int guard = 0;
  while (static_cast<int>(d.size()) < n && guard++ < 100 * n + 1000) {
    const int k = std::min(C - 1, static_cast<int>(rng->Uniform() * C));
    if (visits[static_cast<std::size_t>(k)] >= max_visits) continue;
    ++visits[static_cast<std::size_t>(k)];
    d.push_back(k);
  }
  for (int k = 0; k < C && static_cast<int>(d.size()) < n; ++k)
    while (visits[static_cast<std::size_t>(k)] < max_visits && static_cast<int>(d.size()) < n) {
      ++visits[static_cast<std::size_t>(k)];
      d.push_back(k);
    }
  return d;
}

struct Trial {
  int n = 0;
  ExchangeResult ex;
  Route route;
  double duration_s = 0.0;
};

// I: mean var dz over the envelope = tr(W C) (mm^2); D: log det C = -log det
// of the coefficients' information. Without the exchange's ridge and scaling.
double CriterionValue(const Prediction& pr, const Eigen::MatrixXd& W, Criterion c) {
  if (!pr.identifiable) return std::numeric_limits<double>::quiet_NaN();
  if (c == Criterion::kD) {
    const Eigen::LLT<Eigen::MatrixXd> llt(pr.coefficient_covariance);
    return 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  }
  return (W * pr.coefficient_covariance).trace();
}

void Finish(PlanResult* out, const PlanRequest& r, const InformationModel& im, const Eigen::MatrixXd& W) {
  out->program = ProgramOf(r, out->route);
  out->duration_s = sim::Timeline(out->program).duration_s();
  out->prediction = Predict(im, out->route.poses, out->envelope);
  out->criterion_value = CriterionValue(out->prediction, W, r.criterion);
}

}  // namespace

namespace {

PlanResult PlanWithin(const PlanRequest& r) {
  PlanResult out;
  out.budget_s = r.budget_s;
  out.criterion = r.criterion;
  if (!(r.budget_s > 0.0))
    throw io::InputError("", 0, 0, "plan: no time budget (budget_s or target_max_sigma_um in the request, or --budget-min / --target-max-um)");
  const model::Model m = BuildModel(r);
  const InformationModel im(m, r.scenario, r.passes, r.noise);
  for (const auto& b : m.blocks()) out.block_names.push_back(b.name);
  out.parameter_names = im.parameter_names();
  out.coefficients = im.num_coefficients();
  const Candidates cand = MakeCandidates(r, ResolveCandidates(r));
  const int C = static_cast<int>(cand.poses.size());
  out.candidates = C;
  if (C == 0) throw io::InputError("", 0, 0, "plan: no station's sector sees any candidate direction");
  out.envelope = MakeEnvelope(ResolveEnvelope(r), im);
  const Eigen::MatrixXd W = EnvelopeMoment(im, out.envelope);

  // Can the candidates identify the model at all?
  {
    std::vector<Pose> all = cand.poses;
    const Prediction pa = Predict(im, all, out.envelope);
    if (!pa.identifiable) {
      out.status = PlanStatus::kNotIdentifiable;
      std::string why;
      for (std::size_t k = 0; k < pa.null_directions.size() && k < 4; ++k) why += (k ? "; " : "") + pa.null_directions[k];
      out.message = "the candidate poses cannot identify the model at any budget (rank " + std::to_string(pa.rank) + " of " +
                    std::to_string(pa.parameters) + " parameters: " + why +
                    "); add directions, z or x levels, T positions or load cases the model needs";
      return out;
    }
  }

  ExchangeOptions eo;
  eo.criterion = r.criterion;
  eo.mode = r.exchange;
  eo.max_visits = r.max_visits;
  eo.seed = r.seed;
  eo.restarts = 1;
  sim::Rng rng(r.seed, 0x73697a65ULL);  // "size"
  const int cap = C * r.max_visits;
  std::set<int> stations, passes;
  for (const Pose& p : cand.poses) {
    stations.insert(p.station);
    passes.insert(p.pass);
  }
  const double overhead = static_cast<double>(stations.size() - 1) * r.scenario.program.station_change_s +
                          static_cast<double>(passes.size() - 1) * r.pass_change_s * static_cast<double>(stations.size());
  int exchanges = 0, sweeps = 0;  // over every exchange run of the sizing
  auto run = [&](int n, const std::vector<int>* start, int restarts) {
    Trial t;
    t.n = n;
    ExchangeOptions o = eo;
    o.restarts = restarts;
    t.ex = Exchange(im, cand, W, n, o, start);
    exchanges += t.ex.exchanges;
    sweeps += t.ex.sweeps;
    t.route = PlanRoute(PosesOf(cand, t.ex.design, r.replicates), r);
    t.duration_s = t.route.duration_s();
    return t;
  };

  // Size n (the design; the program has replicates x n dwells) to the budget:
  // n * replicates * (dwell + move) + overhead, refined on the routed time.
  int n = static_cast<int>(std::floor((r.budget_s - overhead) / (r.replicates * (r.dwell_s + 1.0))));
  Trial best;
  std::map<int, double> tried;
  std::vector<int> prev;
  io::Progress progress("plan: sizing to the budget", 0);
  for (int iter = 0; iter < 12 && n >= 1; ++iter) {
    n = std::min(n, cap);
    if (tried.count(n)) break;
    const std::vector<int> start = Resize(prev, n, C, r.max_visits, &rng);
    Trial t = run(n, prev.empty() ? nullptr : &start, 1);
    tried[n] = t.duration_s;
    prev = t.ex.design;
    progress.Message(std::to_string(n * r.replicates) + " dwells: " + Fmt(t.duration_s, 0) + " s");
    const double per = std::max(1e-3, (t.duration_s - overhead) / n);
    int next;
    if (t.duration_s <= r.budget_s) {
      if (t.n > best.n) best = t;
      if (n == cap) break;
      next = n + std::max(1, static_cast<int>(std::floor((r.budget_s - t.duration_s) / per)));
      if (r.budget_s - t.duration_s < per) next = n + 1;
    } else {
      next = n - std::max(1, static_cast<int>(std::ceil((t.duration_s - r.budget_s) / per)));
    }
    if (tried.count(next) && tried[next] > r.budget_s && best.n == next - 1) break;  // n is the largest that fits
    n = next;
  }
  if (best.n == 0) {
    out.status = PlanStatus::kBudgetTooSmall;
    out.message = "the budget of " + Fmt(r.budget_s, 0) + " s fits no program: " + std::to_string(r.replicates) +
                  " dwell(s) of " + Fmt(r.dwell_s) + " s with their moves" +
                  (stations.size() > 1 ? " and the station changes (" + Fmt(overhead, 0) + " s)" : std::string()) + " take longer";
    return out;
  }
  // Final design: more restarts from the sized design; kept only if it still fits.
  Trial fin = run(best.n, &best.ex.design, r.restarts);
  if (fin.duration_s > r.budget_s || !(fin.ex.criterion <= best.ex.criterion)) fin = best;
  out.exchange = fin.ex;
  out.exchange.exchanges = exchanges;
  out.exchange.sweeps = sweeps;
  out.route = fin.route;
  Finish(&out, r, im, W);
  if (!out.prediction.identifiable) {
    out.status = PlanStatus::kBudgetTooSmall;
    std::string why;
    for (std::size_t k = 0; k < out.prediction.null_directions.size() && k < 3; ++k)
      why += (k ? "; " : "") + out.prediction.null_directions[k];
    // The smallest identifiable plan: grow n until the prediction is full rank.
    for (int k = std::max(best.n + 1, static_cast<int>(best.n * 1.25)); k <= cap; k = std::max(k + 1, static_cast<int>(k * 1.25))) {
      Trial t = run(k, nullptr, 1);
      const Prediction pk = Predict(im, t.route.poses, out.envelope);
      if (pk.identifiable) {
        out.min_poses = static_cast<int>(t.route.poses.size());
        out.min_duration_s = sim::Timeline(ProgramOf(r, t.route)).duration_s();
        break;
      }
    }
    out.message = "the budget of " + Fmt(r.budget_s, 0) + " s fits " + std::to_string(best.route.poses.size()) +
                  " dwells, which leave " +
                  std::to_string(out.prediction.parameters - out.prediction.rank) + " of the " +
                  std::to_string(out.prediction.parameters) + " parameters (model, station poses, r0, e) undetermined (" +
                  why + ")" +
                  (out.min_poses > 0 ? "; the smallest identifiable plan found takes " + Fmt(out.min_duration_s, 0) +
                                           " s (" + std::to_string(out.min_poses) + " dwells)"
                                     : std::string());
  }
  return out;
}

}  // namespace

PlanResult MakePlan(const PlanRequest& r) {
  if (!(r.target_max_sigma_um > 0.0)) return PlanWithin(r);
  // The shortest budget whose plan reaches the target: var dz ~ 1 / time
  // proposes the next budget, bisection keeps it inside the bracket.
  const double target_mm = r.target_max_sigma_um / 1000.0;
  const double upper = r.budget_s > 0.0 ? r.budget_s : kTargetBudgetLimit_s;
  PlanRequest q = r;
  q.restarts = 1;  // the search; the budget found is planned again with every restart
  PlanResult best, last;
  bool have = false;
  double lo = 0.0, hi = upper, b = std::min(upper, 600.0);
  io::Progress progress("plan: shortest budget for the target", 0);
  for (int it = 0; it < 16; ++it) {
    q.budget_s = b;
    last = PlanWithin(q);
    if (last.status == PlanStatus::kNotIdentifiable) return last;
    const bool ok = last.status == PlanStatus::kOk;
    progress.Message(Fmt(b, 0) + " s: " + (ok ? Fmt(last.prediction.max_sigma_mm * 1000.0, 2) + " um" : "refused"));
    if (ok && last.prediction.max_sigma_mm <= target_mm) {
      if (!have || last.duration_s < best.duration_s) best = last;
      have = true;
      hi = std::min(hi, b);
    } else {
      lo = std::max(lo, b);
    }
    if (have && hi - lo <= 0.03 * hi) break;
    if (!have && b >= upper) break;
    double next = ok ? b * std::pow(last.prediction.max_sigma_mm / target_mm, 2.0)
                     : std::max(2.0 * b, last.min_duration_s * 1.05);
    if (!(next > lo && next < hi)) next = have ? 0.5 * (lo + hi) : std::min(2.0 * b, upper);
    b = std::min(next, upper);
  }
  if (!have) {
    PlanResult out = last;
    out.status = PlanStatus::kBudgetTooSmall;
    out.message = "no plan within " + Fmt(upper, 0) + " s reaches a predicted max sd of dz of " +
                  Fmt(r.target_max_sigma_um, 2) + " um" +
                  (last.status == PlanStatus::kOk ? " (" + Fmt(last.duration_s, 0) + " s reach " +
                                                        Fmt(last.prediction.max_sigma_mm * 1000.0, 2) + " um)"
                                                  : std::string(": ") + last.message);
    return out;
  }
  q = r;
  q.budget_s = hi;
  PlanResult fin = PlanWithin(q);
  if (fin.status == PlanStatus::kOk && fin.prediction.max_sigma_mm <= target_mm && fin.duration_s <= best.duration_s + 1e-9)
    best = fin;
  best.target_max_sigma_um = r.target_max_sigma_um;
  return best;
}

PlanResult EvaluateProgram(const PlanRequest& r0, const sim::Scenario& program) {
  PlanResult out;
  out.source = "evaluate";
  out.criterion = r0.criterion;
  PlanRequest r = r0;
  r.passes.clear();
  for (const sim::Pass& p : program.program.VisitedPasses()) r.passes.push_back({p.payload_kg, p.arm_id});
  const model::Model m = BuildModel(r);
  const InformationModel im(m, program, r.passes, r.noise);
  for (const auto& b : m.blocks()) out.block_names.push_back(b.name);
  out.parameter_names = im.parameter_names();
  out.coefficients = im.num_coefficients();
  out.envelope = MakeEnvelope(ResolveEnvelope(r), im);
  const sim::Timeline tl(program);
  for (const sim::Segment& g : tl.segments()) {
    if (g.relocating || !(g.dwell_s > r.noise.settle_s)) continue;
    Pose p;
    p.z_mm = g.axes[sim::kAxisZ].p1;
    p.theta_deg = g.axes[sim::kAxisTheta].p1;
    p.x_mm = g.axes[sim::kAxisX].p1;
    p.T_mm = g.axes[sim::kAxisT].p1;
    p.station = g.station;
    p.dwell_s = g.dwell_s;
    for (std::size_t k = 0; k < r.passes.size(); ++k)
      if (r.passes[k].payload_kg == g.payload_kg && r.passes[k].arm_id == g.arm_id) p.pass = static_cast<int>(k);
    if (!program.stations[static_cast<std::size_t>(g.station)].Sees(p.theta_deg)) continue;
    out.route.poses.push_back(p);
    out.route.dwell_s += g.dwell_s;
  }
  out.program = program;
  out.duration_s = tl.duration_s();
  out.budget_s = out.duration_s;
  out.prediction = Predict(im, out.route.poses, out.envelope);
  out.criterion_value = CriterionValue(out.prediction, EnvelopeMoment(im, out.envelope), r.criterion);
  if (!out.prediction.identifiable) {
    out.status = PlanStatus::kBudgetTooSmall;
    out.message = "the program's dwells do not identify the model (rank " + std::to_string(out.prediction.rank) + " of " +
                  std::to_string(out.prediction.parameters) + ")";
  }
  return out;
}

json ToJson(const PlanResult& p, const PlanRequest& r) {
  json j;
  j["format"] = "deflect-plan/1";
  j["source"] = p.source;
  j["status"] = ToString(p.status);
  if (!p.message.empty()) j["message"] = p.message;
  j["model"] = {{"blocks", p.block_names},
                {"coefficients", p.coefficients},
                {"parameters", p.prediction.parameters},
                {"rank", p.prediction.rank},
                {"null_directions", p.prediction.null_directions}};
  j["criterion"] = {{"kind", ToString(p.criterion)}, {"value", p.criterion_value}};
  if (p.target_max_sigma_um > 0.0) j["target_max_sigma_um"] = p.target_max_sigma_um;
  const Route& rt = p.route;
  j["time"] = {{"budget_s", p.budget_s},          {"duration_s", p.duration_s},     {"dwell_s", rt.dwell_s},
               {"move_s", rt.move_s},             {"station_change_s", rt.station_change_s},
               {"pass_change_s", rt.pass_change_s}, {"lock_s", rt.lock_s}};
  json per_station = json::array();
  std::map<int, int> count;
  for (const Pose& q : rt.poses) ++count[q.station];
  for (const auto& [st, n] : count) per_station.push_back({{"station", st}, {"dwells", n}});
  j["dwells"] = {{"total", static_cast<int>(rt.poses.size())}, {"per_station", per_station},
                 {"stops", static_cast<int>(rt.stops.size())}, {"via_points", rt.via_points}};
  if (p.source == "plan") {
    j["exchange"] = {{"mode", ToString(p.exchange.mode)}, {"candidates", p.candidates},
                     {"restarts", r.restarts},             {"sweeps", p.exchange.sweeps},
                     {"exchanges", p.exchange.exchanges},  {"start_criterion", p.exchange.start_criterion},
                     {"criterion", p.exchange.criterion},  {"max_visits", r.max_visits},
                     {"design_dwells", static_cast<int>(p.exchange.design.size())}, {"replicates", r.replicates}};
  }
  j["noise"] = {{"point_um", r.noise.point_um}, {"point_um_per_m", r.noise.point_um_per_m},
                {"dwell_um", r.noise.dwell_um}, {"settle_s", r.noise.settle_s},
                {"sample_rate_hz", p.program.program.sample_rate_hz}};
  json passes = json::array();
  for (const sim::Pass& q : p.program.program.VisitedPasses()) passes.push_back({{"payload_kg", q.payload_kg}, {"arm_id", q.arm_id}});
  j["passes"] = passes;
  const Prediction& pr = p.prediction;
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  j["sigma_mm"] = {{"max", num(pr.max_sigma_mm)}, {"rms", num(pr.rms_sigma_mm)}};
  json axes = json::array();
  for (const auto& [name, values] : p.envelope.axes) axes.push_back({{"name", name}, {"values", values}});
  json sig = json::array();
  for (double v : pr.sigma_mm) sig.push_back(num(v));
  j["grid"] = {{"definition",
                "predicted standard deviation of the fitted dz (mm) at each envelope point; row-major over axes, last "
                "axis fastest; pass indexes passes"},
               {"axes", axes},
               {"sigma_mm", sig}};
  return j;
}

void WritePoseList(std::ostream& out, const PlanResult& p, const PlanRequest& r) {
  out << "# deflect plan: " << p.route.poses.size() << " dwells, " << Fmt(p.duration_s, 0)
      << " s; approach: the axes each dwell is approached on, + from below, - from above; via: a pass-through stop\n";
  out << "order,z_mm,x_mm,theta_deg,T_mm,approach,dwell_s,station,payload_kg,arm_id,measure,t_start_s\n";
  const sim::Scenario& s = p.program;
  sim::AxisArray v, a;
  sim::ProgramLimits(s, &v, &a);
  const auto& stops = p.route.stops;
  if (stops.empty()) return;
  sim::AxisArray at = {stops.front().z_mm, stops.front().theta_deg, 0.0, stops.front().T_mm};
  int station = stops.front().station;
  double t = 0.0;
  for (std::size_t k = 0; k < stops.size(); ++k) {
    const sim::Stop& q = stops[k];
    if (q.station != station) {
      t += s.program.station_change_s;
      station = q.station;
    }
    const sim::AxisArray to = {q.z_mm, q.theta_deg, q.x_mm, q.T_mm};
    std::ostringstream row;
    row << (k + 1) << ',' << Fmt(q.z_mm, 3) << ',' << Fmt(q.x_mm, 3) << ',' << Fmt(q.theta_deg, 3) << ','
        << Fmt(q.T_mm, 3) << ',' << ApproachLabel(p.route, k, r.approach) << ',' << Fmt(q.dwell_s, 3) << ','
        << q.station << ',' << Fmt(q.payload_kg, 3) << ',' << q.arm_id << ',' << (q.measure ? 1 : 0) << ','
        << Fmt(t, 3) << '\n';
    out << row.str();
    t += sim::MoveDuration(at, to, v, a) + q.dwell_s;
    at = to;
  }
}

std::string Summary(const PlanResult& p) {
  std::ostringstream o;
  const Route& rt = p.route;
  o << (p.source == "plan" ? "plan" : "evaluate") << ": model";
  for (const auto& b : p.block_names) o << " [" << b << "]";
  o << ", " << p.prediction.parameters << " parameters (with the station poses, r0, e)\n";
  if (p.source == "plan")
    o << "  candidates " << p.candidates << ", criterion " << ToString(p.criterion) << " ("
      << ToString(p.exchange.mode) << " exchange: " << p.exchange.exchanges << " exchanges in " << p.exchange.sweeps
      << " sweeps)\n";
  o << "  " << rt.poses.size() << " dwells";
  if (!rt.stops.empty()) o << ", " << rt.via_points << " via points";
  o << "; run time " << Fmt(p.duration_s, 0) << " s (" << Fmt(p.duration_s / 60.0, 1) << " min";
  if (p.source == "plan") o << " of a " << Fmt(p.budget_s / 60.0, 1) << " min budget";
  if (p.target_max_sigma_um > 0.0) o << ", the shortest for max sd " << Fmt(p.target_max_sigma_um, 2) << " um";
  o << "): dwell " << Fmt(rt.dwell_s, 0) << " s";
  if (!rt.stops.empty())
    o << ", moves " << Fmt(rt.move_s, 0) << " s, station changes " << Fmt(rt.station_change_s, 0) << " s"
      << (rt.pass_change_s > 0.0 ? ", load changes " + Fmt(rt.pass_change_s, 0) + " s" : std::string());
  o << "\n";
  if (p.prediction.identifiable)
    o << "  predicted sd of dz over the envelope (" << p.envelope.points.size() << " points): max "
      << Fmt(p.prediction.max_sigma_mm * 1000.0, 2) << " um, rms " << Fmt(p.prediction.rms_sigma_mm * 1000.0, 2)
      << " um\n";
  return o.str();
}

}  // namespace libfit::plan
