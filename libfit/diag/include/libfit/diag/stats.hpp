// Distribution tails for the diagnosis' significance tests (groups, not
// samples, are the units). Regularised incomplete beta by Lentz's continued
// fraction (Numerical Recipes 6.4); accurate to ~1e-12 relative.
#pragma once

namespace libfit::diag {

// I_x(a, b), a, b > 0, x in [0, 1]. NaN on invalid arguments.
double RegularizedBeta(double a, double b, double x) noexcept;

// Upper tail P(F > f) of the F distribution with (d1, d2) degrees of freedom.
double FSurvival(double f, double d1, double d2) noexcept;

// Upper tail P(T > t) of Student's t with nu degrees of freedom (one-sided).
double TSurvival(double t, double nu) noexcept;

}  // namespace libfit::diag
