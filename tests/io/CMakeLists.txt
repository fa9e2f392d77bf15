libfit_test(io_reader_test reader_test.cpp LIBS libfit::io)
libfit_test(io_tracker_export_test tracker_export_test.cpp LIBS libfit::io)
libfit_test(io_output_set_test output_set_test.cpp LIBS libfit::io)
libfit_test(io_sha256_test sha256_test.cpp LIBS libfit::io libfit::runtime)
