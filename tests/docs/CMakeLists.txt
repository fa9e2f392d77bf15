# Docs checked against the code: docs/cli.md against every subcommand's
# --help, docs/formats.md against the REPORT.json `deflect fit` writes, every
# fenced `deflect ...` command of README.md and docs/*.md on bundled data run
# (Pages/DocCommands.Run/*), the clock-offset sign on data/split.
find_package(nlohmann_json REQUIRED)
libfit_test(docs_test docs_test.cpp LIBS nlohmann_json::nlohmann_json)
add_dependencies(docs_test deflect)
