/* qdfleet task plugins: the C API a shared library implements so that qd-run, qd-master and
 * qd-worker can optimise a task they were not built with (--plugin LIB).
 *
 * A plugin exports one function, qdfleet_task_plugin_entry(), returning a static
 * qdfleet_task_plugin. A host reads its abi_version first and refuses a plugin built for
 * another version, so a struct of this header is never read under the wrong layout: a
 * change to any struct here raises QDFLEET_TASK_ABI_VERSION.
 *
 * Contract (the fleet's determinism rests on it):
 *  - evaluate() is a pure function of (task parameters, genotype, seed): the same on every
 *    worker, thread, batch split and run. A stochastic task draws all its randomness from
 *    the candidate's seed; a deterministic one ignores it.
 *  - A host creates one evaluator per evaluation thread and calls it from that thread
 *    only, so an evaluator may keep mutable state (a simulator) without locks. Tasks are
 *    read concurrently by several threads' evaluators and must not change after
 *    create_task returns.
 *  - A candidate the archive must not take (a simulation that blew up) is valid = 0. A
 *    valid candidate whose fitness or descriptor is not finite is made invalid by the host.
 *  - An error (evaluate returns non-zero) fails the whole work unit: the master sends it to
 *    another worker and, after scheduler.max_attempts failures, gives up on it (quarantine).
 *    A plugin that crashes takes its worker process with it, with the same outcome.
 *  - Strings the plugin returns (name, version, description) live as long as the library.
 */
#ifndef QDFLEET_TASK_H
#define QDFLEET_TASK_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define QDFLEET_TASK_ABI_VERSION 1

/* The shape of a task: what the master needs to generate genotypes and place descriptors.
 * Arrays belong to the task and live until destroy_task. */
typedef struct qdfleet_task_info {
  int32_t genotype_dim;          /* > 0 */
  const float* genotype_lower;   /* genotype_dim values; NULL: unbounded below */
  const float* genotype_upper;   /* genotype_dim values; NULL: unbounded above */
  const float* init_lower;       /* initial genotypes are uniform in [init_lower, init_upper]; */
  const float* init_upper;       /* NULL: the genotype bounds (which must then be finite) */
  int32_t descriptor_dim;        /* > 0 */
  const double* descriptor_lower; /* descriptor_dim finite values, each below its upper */
  const double* descriptor_upper;
  double qd_offset;              /* added to every fitness in the QD score (makes it >= 0) */
  int32_t episode_length;        /* > 0: candidates run episodes of at most this many steps
                                    and evaluate() writes steps[]; 0: no episodes */
} qdfleet_task_info;

typedef struct qdfleet_task_plugin {
  uint32_t abi_version; /* QDFLEET_TASK_ABI_VERSION, read before anything else */
  const char* name;     /* the task's name in configs: task { name: "..." } */
  const char* version;  /* the task's version: a master hands units only to workers whose
                           plugin has the same name and version */
  const char* description; /* one line for --help and logs */

  /* The task for `parameters` (the config's task.plugin.parameters, verbatim, "" when
   * unset). On bad parameters returns NULL and writes a message (NUL-terminated, at most
   * error_size bytes) to `error`. */
  void* (*create_task)(const char* parameters, char* error, size_t error_size);
  void (*destroy_task)(void* task);
  const qdfleet_task_info* (*task_info)(const void* task);

  /* A per-thread evaluator of `task`; NULL plus a message on failure. */
  void* (*create_evaluator)(const void* task, char* error, size_t error_size);
  void (*destroy_evaluator)(void* evaluator);
  /* Evaluates `count` genotypes stored one after the other (genotype_dim floats each):
   * writes fitness[count], descriptors[count * descriptor_dim] and valid[count], and, for
   * a task with episodes, steps[count] (steps is NULL otherwise): the steps each
   * candidate's episode ran, in [0, episode_length]. seeds[count] are the candidates'
   * episode seeds. Returns 0, or non-zero with a message in `error` when it cannot
   * evaluate the batch. */
  int (*evaluate)(void* evaluator, const float* genotypes, int32_t count, const int64_t* seeds,
                  double* fitness, double* descriptors, uint8_t* valid, int32_t* steps,
                  char* error, size_t error_size);
} qdfleet_task_plugin;

/* The symbol a host looks up. */
#define QDFLEET_TASK_PLUGIN_ENTRY "qdfleet_task_plugin_entry"

#if defined(__GNUC__)
#define QDFLEET_TASK_EXPORT __attribute__((visibility("default")))
#else
#define QDFLEET_TASK_EXPORT
#endif

/* Implemented by the plugin. */
QDFLEET_TASK_EXPORT const qdfleet_task_plugin* qdfleet_task_plugin_entry(void);

#ifdef __cplusplus
}
#endif

#endif /* QDFLEET_TASK_H */
