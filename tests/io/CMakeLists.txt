libfit_test(io_reader_test reader_test.cpp LIBS libfit::io)
libfit_test(io_derived_test derived_test.cpp LIBS libfit::io)
libfit_test(io_classify_test classify_test.cpp LIBS libfit::io)
libfit_test(io_merge_test merge_test.cpp LIBS libfit::io)
