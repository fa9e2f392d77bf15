libfit_test(plot_ticks_test ticks_test.cpp LIBS libfit::plot)
libfit_test(plot_figure_test figure_test.cpp LIBS libfit::plot libfit::io)
