#include "libfit/diag/stats.hpp"

#include <boost/math/distributions/fisher_f.hpp>
#include <boost/math/distributions/students_t.hpp>

#include <cmath>
#include <limits>

namespace libfit::diag {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Errors as NaN instead of exceptions (noexcept interface).
using Policy = boost::math::policies::policy<boost::math::policies::domain_error<boost::math::policies::ignore_error>,
                                             boost::math::policies::overflow_error<boost::math::policies::ignore_error>,
                                             boost::math::policies::evaluation_error<boost::math::policies::ignore_error>>;

}  // namespace

double FSurvival(double f, double d1, double d2) noexcept {
  if (!(d1 > 0.0) || !(d2 > 0.0) || std::isnan(f)) return kNaN;
  if (f <= 0.0) return 1.0;
  if (std::isinf(f)) return 0.0;
  return boost::math::cdf(boost::math::complement(boost::math::fisher_f_distribution<double, Policy>(d1, d2), f));
}

double TSurvival(double t, double nu) noexcept {
  if (!(nu > 0.0) || std::isnan(t)) return kNaN;
  if (std::isinf(t)) return t > 0 ? 0.0 : 1.0;
  return boost::math::cdf(boost::math::complement(boost::math::students_t_distribution<double, Policy>(nu), t));
}

double TQuantile(double confidence, double nu) noexcept {
  if (!(nu > 0.0) || !(confidence > 0.0 && confidence < 1.0)) return kNaN;
  return boost::math::quantile(boost::math::complement(boost::math::students_t_distribution<double, Policy>(nu),
                                                       0.5 * (1.0 - confidence)));
}

}  // namespace libfit::diag
