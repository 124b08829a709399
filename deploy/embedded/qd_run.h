// qd-run's program as a function, for qd-run itself and for the Python binding's
// qdfleet.run (which registers its function's evaluator first: worker/evaluators/
// external_evaluator.h).
#pragma once

#include <string>

namespace qdfleet {

// Runs qd-run with these arguments (argv[0] is the program's name) and returns its exit
// code; throws what run_cli maps to exit codes (ConfigError: 2). `out_dir`, unless null, is
// set to the run's output directory once it is known.
int qd_run_program(int argc, char** argv, std::string* out_dir = nullptr);

}  // namespace qdfleet
