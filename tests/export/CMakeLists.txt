libfit_test(export_legacy_test legacy_test.cpp LIBS libfit::export libfit::runtime)
target_include_directories(export_legacy_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)  # runtime/fixtures.hpp
libfit_test(export_envelope_test envelope_test.cpp LIBS libfit::export libfit::runtime libfit::model)
