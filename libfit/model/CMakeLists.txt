add_library(libfit_model
  src/basis.cpp
  src/model.cpp
  src/paper.cpp
  src/closed_form_check.cpp
  src/invertibility.cpp)
libfit_installed_module(model)
