libfit_test(runtime_sha256_test sha256_test.cpp LIBS libfit::runtime)
libfit_test(runtime_comp_file_test comp_file_test.cpp LIBS libfit::runtime)
