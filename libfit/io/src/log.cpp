#include "libfit/io/log.hpp"

#include <cmath>

namespace libfit::io {

const char* ToString(SampleClass c) noexcept {
  switch (c) {
    case SampleClass::kSettled: return "settled";
    case SampleClass::kNoMeasurement: return "no_measurement";
    case SampleClass::kDynamic: return "dynamic";
    case SampleClass::kRelock: return "relock";
  }
  return "unknown";
}

const std::vector<double>* Log::Find(const std::string& name) const noexcept {
  const std::vector<double>* v = nullptr;
  if (name == "t_s") v = &t_s;
  else if (name == "z_mm") v = &z_mm;
  else if (name == "theta_deg") v = &theta_deg;
  else if (name == "x_mm") v = &x_mm;
  else if (name == "T_mm") v = &T_mm;
  else if (name == "X_mm") v = &X_mm;
  else if (name == "Y_mm") v = &Y_mm;
  else if (name == "Z_mm") v = &Z_mm;
  else if (name == "comp_mm") v = &comp_mm;
  if (v != nullptr) return v->size() == size() ? v : nullptr;
  for (const auto* group : {&extra, &derived})
    for (const Channel& c : *group)
      if (c.name == name) return c.values.size() == size() ? &c.values : nullptr;
  return nullptr;
}

bool Log::measured(std::size_t i) const noexcept {
  if (i >= X_mm.size() || i >= Y_mm.size() || i >= Z_mm.size()) return false;
  if (i < valid.size() && valid[i] == 0) return false;
  return std::isfinite(X_mm[i]) && std::isfinite(Y_mm[i]) && std::isfinite(Z_mm[i]);
}

}  // namespace libfit::io
