libfit_test(plot_ticks_test ticks_test.cpp LIBS libfit::plot)
libfit_test(plot_figure_test figure_test.cpp LIBS libfit::plot libfit::io)
libfit_test(plot_fit_plots_test fit_plots_test.cpp LIBS libfit::plot libfit::io)
libfit_test(plot_path_plot_test path_plot_test.cpp LIBS libfit::plot)
libfit_test(plot_html_test html_test.cpp LIBS libfit::plot libfit::io)
libfit_test(plot_from_fit_test from_fit_test.cpp LIBS libfit::plot libfit::fit)
libfit_test(plot_cli_test cli_plot_test.cpp LIBS libfit::plot)
add_dependencies(plot_cli_test deflect)

# The report of real fits in headless Chromium at 1280 px:
# screenshots and a PDF print kept in build/tests/artifacts/. Skipped (77)
# only when chromium is missing and DEFLECT_REQUIRE_BROWSER / CI are unset;
# bootstrap.sh test installs chromium and requires it. Not under sanitizers.
if(NOT LIBFIT_SANITIZE)
  find_package(Python3 COMPONENTS Interpreter)
  if(Python3_Interpreter_FOUND)
    add_test(NAME ReportHtmlBrowser.Chromium1280
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/report_browser_test.py
                     --deflect $<TARGET_FILE:deflect> --source ${PROJECT_SOURCE_DIR}
                     --artifacts ${PROJECT_BINARY_DIR}/tests/artifacts)
    set_tests_properties(ReportHtmlBrowser.Chromium1280 PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200)
  endif()
endif()
