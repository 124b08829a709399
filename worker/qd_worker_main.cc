// qd-worker: a stateless evaluation process. Start as many as you like, anywhere on the
// LCM network; each pulls work from whichever master is running.
#include "common/cli.h"
#include "common/memory_tuning.h"
#include "worker/worker_program.h"

int main(int argc, char** argv) {
  qdfleet::keep_large_buffers_in_the_heap();
  return qdfleet::run_cli("qd-worker", qdfleet::qd_worker_program, argc, argv);
}
