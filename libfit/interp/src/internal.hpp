// Private state types of Interpolator (shared by interpolator.cpp and plan.cpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "libfit/interp/interpolator.hpp"

namespace libfit::interp {

// Generates the unfiltered rate u[n] (s units per sample) of one segment so
// that the acc/dec filter output sums exactly to the length L:
//   sum y = sum u + k P,  k = Lag(dec) - Lag(acc),  P = sum of positive steps of u.
// The input follows target = rate * override; the last input is the
// fractional remainder. Override and pause act here, upstream of the filter.
struct Interpolator::Generator {
  double L = 0.0, E = 0.0, P = 0.0, u_prev = 0.0, k = 0.0;
  bool done = false;
  long done_at = -1, last_inc = -1, last_dec = -1;
  int settle_acc = 0, settle_dec = 0;

  void Reset(double length, const FilterShape& acc, const FilterShape& dec) noexcept {
    L = length;
    E = P = u_prev = 0.0;
    k = dec.Lag() - acc.Lag();
    settle_acc = acc.Settle();
    settle_dec = dec.Settle();
    done = false;
    done_at = last_inc = last_dec = -1;
  }

  double Step(double target, long n) noexcept {
    double u = 0.0;
    if (!done) {
      const double eps = 1e-13 * std::fmax(1.0, L);
      const double cand = std::fmax(0.0, target);
      const double pc = P + std::fmax(cand - u_prev, 0.0);
      const double room_c = L - E - k * pc;
      if (cand < room_c - eps) {
        u = cand;
        P = pc;
      } else {
        const double room = L - E - k * P;  // to emit when stopping without a further rise
        if (room <= u_prev + eps || cand <= u_prev) {
          u = std::fmax(0.0, std::fmin(room, std::fmax(u_prev, cand)));
          done = true;
        } else if (1.0 + k > 0.0) {
          // Rise to x with x = L - E - k (P + x - u_prev).
          const double x = (room + k * u_prev) / (1.0 + k);
          if (x > u_prev && x <= cand) {
            u = x;
            P += x - u_prev;
            done = true;
          } else {
            u = u_prev;
          }
        } else {
          u = u_prev;
        }
      }
      E += u;
      if (done) done_at = n;
    }
    if (u > u_prev) last_inc = n;
    if (u < u_prev) last_dec = n;
    u_prev = u;
    return u;
  }

  // Last step with a nonzero filter output once done.
  long LastMotion() const noexcept {
    const long c = u_prev > 0.0 ? done_at + 1 : std::max(last_dec, done_at);
    return std::max(c + settle_dec, last_inc + settle_acc) - 1;
  }

  // Filter outputs still to come, counted from step n (before it is computed).
  long Remaining(double target, long n) const noexcept {
    if (done) return std::max(0L, LastMotion() - n + 1);
    if (!(target > 0.0)) return std::numeric_limits<long>::max() / 4;
    const double room = std::fmax(0.0, L - E - k * P);
    const long g = std::max(1L, static_cast<long>(std::ceil(room / target - 1e-9)));
    const long inc = target > u_prev ? n : last_inc;
    const long last = std::max(n + g + settle_dec, inc + settle_acc) - 1;
    return last - n + 1;
  }
};

struct Interpolator::Slot {
  int seg = -1;
  Generator gen;
  AccDecFilter filt;
  double s = 0.0;
  long started = 0;  // step the segment started (single method)
  Joints q_prev{}, contrib{};
};

}  // namespace libfit::interp
