// qd-run: the embedded mode. Master and N worker threads in one process, over an
// in-process LCM bus (memq://): the same code paths as qd-master + qd-worker, no network.
#include "common/cli.h"
#include "common/memory_tuning.h"
#include "deploy/embedded/qd_run.h"

int main(int argc, char** argv) {
  qdfleet::keep_large_buffers_in_the_heap();
  return qdfleet::run_cli("qd-run", [](int c, char** v) { return qdfleet::qd_run_program(c, v); }, argc, argv);
}
