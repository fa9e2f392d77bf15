// Distribution tails for the diagnosis' tests (dwell groups or sweeps, not
// samples, are the units), from Boost.Math.
#pragma once

namespace libfit::diag {

// Upper tail P(F > f) of the F distribution with (d1, d2) degrees of freedom.
// NaN on invalid arguments.
double FSurvival(double f, double d1, double d2) noexcept;

// Upper tail P(T > t) of Student's t with nu degrees of freedom (one-sided).
double TSurvival(double t, double nu) noexcept;

// Two-sided Student t quantile: P(|T| <= q) = confidence.
double TQuantile(double confidence, double nu) noexcept;

}  // namespace libfit::diag
