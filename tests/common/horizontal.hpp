// A horizontal block's displacement (mm, along its axis) evaluated as the
// same block would be as a sag, in a model of its own: an evaluation that
// does not go through the fit's own HorizontalOf. Links are dropped (the
// coefficients are copied as they are, already resolved).
#pragma once

#include "libfit/model/model.hpp"

namespace libfit::test {

inline double HorizontalAsSag(const model::Model& m, const model::Block& b, const double* in) {
  model::Model one(m.variables());
  model::Block v = b;
  v.axis = model::kAxisSag;
  v.links.clear();
  one.AddBlock(v);
  for (int k = 0; k < b.size; ++k)
    one.coefficients()[static_cast<std::size_t>(k)] = m.coefficients()[static_cast<std::size_t>(b.offset + k)];
  return one.Evaluate(in);
}

}  // namespace libfit::test
