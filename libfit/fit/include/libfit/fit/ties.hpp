// Tied coefficients of scaling blocks (model::Block::scales): a block that
// scales block b has coefficients c[j n + i] = k_j c_b[i], so the fit's free
// parameters are the untied coefficients and the scales k_j. This is the
// map between the two, in the fit's order: tangent = [untied coefficients
// in model order, then k of every scaling block in block order]. Linked
// coefficients (model::Block::links) are linear in free ones, c[a] =
// sum w c[b], and are not in the tangent either.
#pragma once

#include <Eigen/Core>
#include <ceres/manifold.h>

#include <string>
#include <utility>
#include <vector>

#include "libfit/model/model.hpp"

namespace libfit::fit {

class CoefficientTies {
 public:
  explicit CoefficientTies(const model::Model& model);

  bool any() const noexcept { return !tied_.empty() || !linked_.empty(); }
  int ambient_size() const noexcept { return ambient_; }
  int tangent_size() const noexcept { return static_cast<int>(free_.size()) + num_scales_; }
  // Model coefficient of tangent k < free count, or -1 for a scale.
  int AmbientOf(int tangent) const noexcept;
  // Tangent index of a model coefficient, or -1 when it is tied.
  int TangentOf(int ambient) const noexcept { return tangent_of_[static_cast<std::size_t>(ambient)]; }
  // Names of the tangent parameters, given the names of the model coefficients.
  std::vector<std::string> TangentNames(const model::Model& model, const std::vector<std::string>& coef_names) const;

  // The scales k (least squares over each block, from the ambient values c).
  Eigen::VectorXd Scales(const double* c) const;
  // Makes c consistent: linked coefficients from their sources, then tied
  // coefficients = k (x) base, for the given k.
  void Apply(const Eigen::VectorXd& scales, double* c) const;
  // d c / d tangent at c (ambient x tangent).
  Eigen::MatrixXd PlusJacobian(const double* c) const;
  // Effective design row for the untied coefficients with the scales held:
  // row_free[i] = row[i] + sum over the blocks scaling i's block of k_j row[tied(j, i)]
  // (sag = row_free . c_free + 0 for the tied part), and row[b] += w row[a]
  // for each link; tied and linked entries set to 0.
  void FoldTiedRow(const Eigen::VectorXd& scales, double* row) const;

  // A Ceres manifold for the coefficient parameter block (the caller owns it;
  // it keeps a copy of this map).
  ceres::Manifold* NewManifold() const;

 private:
  struct Tie {
    int offset = 0, size = 0;           // the scaling block's coefficients
    int base_offset = 0, base_size = 0; // the block it scales
    int q = 0;                          // scale functions
    int scale_offset = 0;               // first k in the scales vector
    std::string name;
  };
  int ambient_ = 0, num_scales_ = 0;
  std::vector<int> free_;               // tangent k -> ambient
  std::vector<int> tangent_of_;         // ambient -> tangent or -1
  std::vector<Tie> tied_;
  struct Linked {
    int ambient = 0;
    std::vector<std::pair<int, double>> terms;  // (ambient source, weight)
  };
  std::vector<Linked> linked_;
};

}  // namespace libfit::fit
