# The deflect binary run as a user runs it, checking the files it leaves:
# outputs as one transaction, special targets, same-file refusal, stdout
# errors, signals, resource bounds.
libfit_test(cli_outputs_test outputs_test.cpp LIBS libfit::runtime)
add_dependencies(cli_outputs_test deflect)
