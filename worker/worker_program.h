// qd-worker's program as a function, for qd-worker itself and for the Python binding's
// qdfleet.serve (which registers its function's evaluator first: worker/evaluators/
// external_evaluator.h).
#pragma once

namespace qdfleet {

// Runs qd-worker with these arguments (argv[0] is the program's name) until SIGINT or
// SIGTERM (or the run's end, with --exit-on-done) and returns its exit code; throws what
// run_cli maps to exit codes (ConfigError: 2).
int qd_worker_program(int argc, char** argv);

}  // namespace qdfleet
