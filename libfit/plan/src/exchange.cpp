#include "libfit/plan/exchange.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "libfit/io/progress.hpp"
#include "libfit/sim/random.hpp"

namespace libfit::plan {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kRidge = 1e-6;  // per scaled parameter: a millionth of a typical dwell's information

// Commanded value of direction th for station st: th + 360 k within [lo, hi],
// nearest the sector centre; NaN if none.
double Representative(double th, const sim::Station& st, double lo, double hi) {
  double best = std::numeric_limits<double>::quiet_NaN(), bd = kInf;
  for (int k = -3; k <= 3; ++k) {
    const double v = th + 360.0 * k;
    if (v < lo - 1e-9 || v > hi + 1e-9) continue;
    const double d = std::abs(v - st.sector_center_deg);
    if (d < bd - 1e-9) {
      bd = d;
      best = v;
    }
  }
  return best;
}

// Scaled problem: blocks U_c = D J_c^T (p x 3) of every candidate, D from the
// candidates' mean information, so each parameter's scale is ~1 per dwell.
struct Scaled {
  int p = 0, pn = 0, nc = 0;
  Eigen::VectorXd d;    // scaling, p
  Eigen::MatrixXd U;    // p x 3C
  Eigen::MatrixXd Ws;   // p x p: D W D on the coefficient block
};

Scaled Scale(const InformationModel& im, const Candidates& c, const Eigen::MatrixXd& W) {
  Scaled s;
  s.p = im.num_parameters();
  s.pn = im.num_nuisance();
  s.nc = im.num_coefficients();
  const int C = static_cast<int>(c.poses.size());
  s.U.resize(s.p, 3 * C);
  for (int k = 0; k < C; ++k) s.U.middleCols(3 * k, 3) = im.Block(c.poses[static_cast<std::size_t>(k)]).transpose();
  s.d.resize(s.p);
  for (int r = 0; r < s.p; ++r) {
    const double m = s.U.row(r).squaredNorm() / std::max(C, 1);
    s.d[r] = m > 0.0 ? 1.0 / std::sqrt(m) : 1.0;
  }
  s.U = s.d.asDiagonal() * s.U;
  s.Ws = Eigen::MatrixXd::Zero(s.p, s.p);
  s.Ws.bottomRightCorner(s.nc, s.nc) = s.d.tail(s.nc).asDiagonal() * W * s.d.tail(s.nc).asDiagonal();
  return s;
}

struct State {
  Eigen::MatrixXd M, A, B, An;
  double phi = kInf;
};

double LogDet(const Eigen::LLT<Eigen::MatrixXd>& llt) {
  return 2.0 * llt.matrixLLT().diagonal().array().log().sum();
}

// Criterion and inverses from M (scaled, with the ridge).
void Refresh(const Scaled& s, Criterion crit, State* st) {
  Eigen::LLT<Eigen::MatrixXd> llt(st->M);
  if (llt.info() != Eigen::Success) {
    st->phi = kInf;
    return;
  }
  st->A = llt.solve(Eigen::MatrixXd::Identity(s.p, s.p));
  if (crit == Criterion::kI) {
    st->B = st->A * s.Ws * st->A;
    st->phi = (s.Ws.bottomRightCorner(s.nc, s.nc) * st->A.bottomRightCorner(s.nc, s.nc)).trace();
  } else {
    Eigen::LLT<Eigen::MatrixXd> ln(st->M.topLeftCorner(s.pn, s.pn));
    if (ln.info() != Eigen::Success) {
      st->phi = kInf;
      return;
    }
    st->An = ln.solve(Eigen::MatrixXd::Identity(s.pn, s.pn));
    st->phi = -(LogDet(llt) - LogDet(ln));
  }
}

State Build(const Scaled& s, Criterion crit, const std::vector<int>& design) {
  State st;
  st.M = kRidge * Eigen::MatrixXd::Identity(s.p, s.p);
  for (int c : design) {
    const auto U = s.U.middleCols(3 * c, 3);
    st.M.noalias() += U * U.transpose();
  }
  Refresh(s, crit, &st);
  return st;
}

// A candidate's products with the current state: G = A U (p x 3), H = B U (I)
// or Gn = An Un (D, pn x 3); views into the Fedorov caches or into Owned.
struct View {
  Eigen::Ref<const Eigen::MatrixXd> U, G, H;
};
struct Owned {
  Eigen::MatrixXd U, G, H;
};

Owned Products(const Scaled& s, Criterion crit, const State& st, int c) {
  Owned v;
  v.U = s.U.middleCols(3 * c, 3);
  v.G.noalias() = st.A * v.U;
  if (crit == Criterion::kI) v.H.noalias() = st.B * v.U;
  else v.H.noalias() = st.An * v.U.topRows(s.pn);
  return v;
}

// Change of the criterion when candidate a replaces candidate r:
// M' = M + U S U^T, U = [U_a U_r], S = diag(I, -I).
double Delta(const Scaled& s, Criterion crit, const View& a, const View& r) {
  using M3 = Eigen::Matrix<double, 6, 6>;
  M3 Q;
  Q.topLeftCorner<3, 3>().noalias() = a.U.transpose() * a.G;
  Q.topRightCorner<3, 3>().noalias() = a.U.transpose() * r.G;
  Q.bottomLeftCorner<3, 3>() = Q.topRightCorner<3, 3>().transpose();
  Q.bottomRightCorner<3, 3>().noalias() = r.U.transpose() * r.G;
  M3 S = M3::Identity();
  S.bottomRightCorner<3, 3>() *= -1.0;
  M3 L;  // I: U^T B U; D: Un^T An Un
  const auto ua = a.U.topRows(crit == Criterion::kI ? s.p : s.pn), ur = r.U.topRows(crit == Criterion::kI ? s.p : s.pn);
  L.topLeftCorner<3, 3>().noalias() = ua.transpose() * a.H;
  L.topRightCorner<3, 3>().noalias() = ua.transpose() * r.H;
  L.bottomLeftCorner<3, 3>() = L.topRightCorner<3, 3>().transpose();
  L.bottomRightCorner<3, 3>().noalias() = ur.transpose() * r.H;
  if (crit == Criterion::kI) {
    // tr(W A') = tr(W A) - tr(K^-1 U^T B U), K = S + U^T A U (Woodbury).
    const Eigen::FullPivLU<M3> lu(S + Q);
    if (!lu.isInvertible()) return kInf;
    return -(lu.solve(L)).trace();
  }
  // det M' / det M = det(I + S Q); likewise for the nuisance block.
  const double det = (M3::Identity() + S * Q).determinant();
  const double detn = (M3::Identity() + S * L).determinant();
  if (!(det > 0.0) || !(detn > 0.0)) return kInf;
  return -(std::log(det) - std::log(detn));
}

void Shuffle(std::vector<int>* v, sim::Rng* rng) {
  for (std::size_t i = v->size(); i > 1; --i) {
    const std::size_t j = static_cast<std::size_t>(rng->Uniform() * static_cast<double>(i));
    std::swap((*v)[i - 1], (*v)[std::min(j, i - 1)]);
  }
}

std::vector<int> RandomDesign(int C, int n, int max_visits, sim::Rng* rng) {
  std::vector<int> pool;
  for (int v = 0; v < max_visits; ++v)
    for (int c = 0; c < C; ++c) pool.push_back(c);
  Shuffle(&pool, rng);
  pool.resize(static_cast<std::size_t>(std::min<int>(n, static_cast<int>(pool.size()))));
  return pool;
}

}  // namespace

int Candidates::Find(const std::array<int, 6>& c) const noexcept {
  std::size_t k = 0;
  for (int i = 0; i < 6; ++i) {
    if (c[static_cast<std::size_t>(i)] < 0 || c[static_cast<std::size_t>(i)] >= levels[static_cast<std::size_t>(i)]) return -1;
    k = k * static_cast<std::size_t>(levels[static_cast<std::size_t>(i)]) + static_cast<std::size_t>(c[static_cast<std::size_t>(i)]);
  }
  return k < index.size() ? index[k] : -1;
}

std::vector<int> Candidates::Neighbours(int i) const {
  std::vector<int> out;
  const std::array<int, 6> base = coords[static_cast<std::size_t>(i)];
  for (std::size_t k = 0; k < 6; ++k)
    for (int l = 0; l < levels[k]; ++l) {
      if (l == base[k]) continue;
      std::array<int, 6> c = base;
      c[k] = l;
      const int j = Find(c);
      if (j >= 0) out.push_back(j);
    }
  return out;
}

Candidates MakeCandidates(const PlanRequest& r, const GridSpec& g) {
  Candidates c;
  const sim::Scenario& s = r.scenario;
  c.levels = {static_cast<int>(r.passes.size()), static_cast<int>(s.stations.size()), static_cast<int>(g.T_mm.size()),
              static_cast<int>(g.theta_deg.size()), static_cast<int>(g.z_mm.size()), static_cast<int>(g.x_mm.size())};
  std::size_t total = 1;
  for (int l : c.levels) total *= static_cast<std::size_t>(l);
  c.index.assign(total, -1);
  const double ot = r.approach.overtravel_deg;
  const double lo = s.robot.theta_min_deg + (r.approach.direction[1] > 0 ? ot : 0.0);
  const double hi = s.robot.theta_max_deg - (r.approach.direction[1] < 0 ? ot : 0.0);
  std::size_t k = 0;
  std::array<int, 6> q{};
  for (q[0] = 0; q[0] < c.levels[0]; ++q[0])
    for (q[1] = 0; q[1] < c.levels[1]; ++q[1])
      for (q[2] = 0; q[2] < c.levels[2]; ++q[2])
        for (q[3] = 0; q[3] < c.levels[3]; ++q[3])
          for (q[4] = 0; q[4] < c.levels[4]; ++q[4])
            for (q[5] = 0; q[5] < c.levels[5]; ++q[5], ++k) {
              const sim::Station& st = s.stations[static_cast<std::size_t>(q[1])];
              const double th = g.theta_deg[static_cast<std::size_t>(q[3])];
              if (!st.Sees(th)) continue;
              const double rep = Representative(th, st, lo, hi);
              if (!std::isfinite(rep)) continue;
              Pose p;
              p.pass = q[0];
              p.station = q[1];
              p.T_mm = g.T_mm[static_cast<std::size_t>(q[2])];
              p.theta_deg = rep;
              p.z_mm = g.z_mm[static_cast<std::size_t>(q[4])];
              p.x_mm = g.x_mm[static_cast<std::size_t>(q[5])];
              p.dwell_s = r.dwell_s;
              c.index[k] = static_cast<int>(c.poses.size());
              c.poses.push_back(p);
              c.coords.push_back(q);
            }
  return c;
}

double DesignCriterion(const InformationModel& im, const Candidates& c, const Eigen::MatrixXd& W,
                       const std::vector<int>& design, Criterion criterion) {
  const Scaled s = Scale(im, c, W);
  return Build(s, criterion, design).phi;
}

ExchangeResult Exchange(const InformationModel& im, const Candidates& c, const Eigen::MatrixXd& W, int n,
                        const ExchangeOptions& o, const std::vector<int>* start) {
  const int C = static_cast<int>(c.poses.size());
  if (C == 0 || n < 1) throw std::invalid_argument("Exchange: no candidates or n < 1");
  n = std::min(n, C * o.max_visits);
  const Scaled s = Scale(im, c, W);
  const Criterion crit = o.criterion;
  // Fedorov keeps the products of every candidate (p x 3C) up to date: a
  // recomputation of 12 p^2 C flops per accepted exchange.
  const double fedorov_cost = 12.0 * s.p * s.p * static_cast<double>(C);
  ExchangeMode mode = o.mode;
  if (mode == ExchangeMode::kAuto) mode = fedorov_cost <= 4e7 ? ExchangeMode::kFedorov : ExchangeMode::kCoordinate;
  ExchangeResult best;
  best.mode = mode;
  sim::Rng rng(o.seed, 0x706c616eULL);  // "plan"
  io::Progress progress("plan: exchange", static_cast<std::size_t>(o.restarts));
  for (int restart = 0; restart < o.restarts; ++restart) {
    std::vector<int> design = restart == 0 && start != nullptr ? *start : RandomDesign(C, n, o.max_visits, &rng);
    std::vector<int> visits(static_cast<std::size_t>(C), 0);
    for (int d : design) ++visits[static_cast<std::size_t>(d)];
    State st = Build(s, crit, design);
    ExchangeResult cur;
    cur.start_criterion = st.phi;
    Eigen::MatrixXd Gall, Hall;  // Fedorov caches
    auto refresh_cache = [&]() {
      if (mode != ExchangeMode::kFedorov || !std::isfinite(st.phi)) return;  // (a singular start: no cache, no exchange)
      Gall = st.A * s.U;
      Hall = crit == Criterion::kI ? Eigen::MatrixXd(st.B * s.U) : Eigen::MatrixXd(st.An * s.U.topRows(s.pn));
    };
    const bool cached = mode == ExchangeMode::kFedorov;
    auto cache_view = [&](int cand) {
      return View{s.U.middleCols(3 * cand, 3), Gall.middleCols(3 * cand, 3), Hall.middleCols(3 * cand, 3)};
    };
    refresh_cache();
    std::vector<int> order(design.size()), all(static_cast<std::size_t>(C));
    for (int k = 0; k < C; ++k) all[static_cast<std::size_t>(k)] = k;
    for (int sweep = 0; sweep < o.max_sweeps; ++sweep) {
      bool improved = false;
      for (std::size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
      Shuffle(&order, &rng);
      for (int pos : order) {
        const int i = design[static_cast<std::size_t>(pos)];
        if (!std::isfinite(st.phi)) break;
        const Owned oi = cached ? Owned{} : Products(s, crit, st, i);
        const View vi = cached ? cache_view(i) : View{oi.U, oi.G, oi.H};
        const std::vector<int> nb = cached ? all : c.Neighbours(i);
        double bd = kInf;
        int bj = -1;
        for (int j : nb) {
          if (j == i || visits[static_cast<std::size_t>(j)] >= o.max_visits) continue;
          double dlt;
          if (cached) {
            dlt = Delta(s, crit, cache_view(j), vi);
          } else {
            const Owned oj = Products(s, crit, st, j);
            dlt = Delta(s, crit, View{oj.U, oj.G, oj.H}, vi);
          }
          if (dlt < bd) {
            bd = dlt;
            bj = j;
          }
        }
        if (bj < 0 || !(bd < -1e-10 * std::max(std::abs(st.phi), 1e-300))) continue;
        State next;
        const auto Uj = s.U.middleCols(3 * bj, 3), Ui = s.U.middleCols(3 * i, 3);
        next.M = st.M + Uj * Uj.transpose() - Ui * Ui.transpose();
        Refresh(s, crit, &next);
        if (!(next.phi < st.phi)) continue;  // the update's prediction did not hold: keep the design
        st = std::move(next);
        design[static_cast<std::size_t>(pos)] = bj;
        --visits[static_cast<std::size_t>(i)];
        ++visits[static_cast<std::size_t>(bj)];
        cur.history.push_back(st.phi);
        ++cur.exchanges;
        improved = true;
        refresh_cache();
      }
      ++cur.sweeps;
      if (!improved) break;
      if (sweep % 4 == 3) {  // guard against drift of the running M: rebuild it from the design
        st = Build(s, crit, design);
        refresh_cache();
      }
    }
    cur.design = design;
    cur.criterion = Build(s, crit, design).phi;
    best.exchanges += cur.exchanges;
    best.sweeps += cur.sweeps;
    if (restart == 0 || cur.criterion < best.criterion) {
      best.design = std::move(cur.design);
      best.criterion = cur.criterion;
      best.start_criterion = cur.start_criterion;
      best.history = std::move(cur.history);
    }
    progress.Update(static_cast<std::size_t>(restart + 1));
  }
  return best;
}

}  // namespace libfit::plan
