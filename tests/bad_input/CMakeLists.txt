# Bad-input corpus: runs the built deflect on every case of cases.json; and
# the path-file reader's regressions from fuzzing (tests/fuzz).
find_package(nlohmann_json REQUIRED)
libfit_test(bad_input_test bad_input_test.cpp LIBS nlohmann_json::nlohmann_json)
add_dependencies(bad_input_test deflect)
libfit_test(path_file_test path_file_test.cpp LIBS libfit::io)
