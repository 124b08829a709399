// qd-bench-physics: evaluations per second per core of the physics tasks.
//
//   qd-bench-physics [--tasks ant_omni,ant_uni,...] [--episodes N] [--threads T]
//                    [--episode-length L]
//
// For each task: (1) the evaluator pipeline (policy, observations, rewards, descriptors)
// on random genotypes, one thread and T threads; (2) the same model stepped bare (reset,
// then the same number of physics steps with random constant torques, no policy). The
// pipeline/bare ratio is taken on control steps per second, since early terminations make
// pipeline episodes shorter.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/rng.h"
#include "common/tasks/task_spec.h"
#include "worker/physics/episode.h"

using namespace qdfleet;

namespace {

struct Timing {
  double seconds = 0;
  long episodes = 0, steps = 0;
};

// `n` initial genotypes of the task (uniform in its initialisation box).
std::vector<float> random_genotypes(const RobotTaskInfo& task, int n, uint64_t key) {
  config::TaskConfig c;
  c.set_name(task.name);
  const TaskSpec spec = make_task_spec(c);
  std::vector<float> g(static_cast<size_t>(spec.genotype_dim) * n);
  Rng rng(key);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < spec.genotype_dim; ++k)
      g[static_cast<size_t>(i) * spec.genotype_dim + k] =
          spec.init_lower[k] + (spec.init_upper[k] - spec.init_lower[k]) * static_cast<float>(rng.uniform());
  return g;
}

Timing run_pipeline(const RobotTaskInfo& task, const RobotTaskParams& params, int episodes,
                    int threads) {
  std::vector<Timing> per(threads);
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&, t] {
      RobotEpisode ep(task, params);
      const auto g = random_genotypes(task, episodes, 1000 + t);
      for (int i = 0; i < episodes; ++i) {
        const EpisodeResult r =
            ep.run(g.data() + static_cast<size_t>(i) * ep.genotype_dim(), i);
        per[t].steps += r.valid ? r.steps : params.episode_length;
        ++per[t].episodes;
      }
    });
  for (auto& th : pool) th.join();
  Timing total;
  total.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const auto& p : per) {
    total.episodes += p.episodes;
    total.steps += p.steps;
  }
  return total;
}

Timing run_bare(const RobotTaskInfo& task, const RobotTaskParams& params, int episodes) {
  const RobotSetup setup = robot_setup(task);
  PhysicsWorld world(setup.model, setup.world);
  const int n = world.num_joints();
  std::vector<double> tau(n);
  Rng rng(7);
  Timing t;
  const auto t0 = std::chrono::steady_clock::now();
  for (int e = 0; e < episodes; ++e) {
    world.reset();
    for (int j = 0; j < n; ++j) {
      const double a = 2 * rng.uniform() - 1;
      tau[j] = setup.world.position_servos ? a * 0.5 : a * setup.model.bodies[j + 1].gear;
    }
    for (int s = 0; s < params.episode_length; ++s) {
      for (int k = 0; k < setup.substeps; ++k) {
        if (setup.world.position_servos)
          world.set_position_targets(tau.data());
        else
          world.set_torques(tau.data());
        world.step();
      }
    }
    ++t.episodes;
    t.steps += params.episode_length;
  }
  t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  std::string tasks =
      "ant_omni,ant_uni,anttrap,walker2d_uni,halfcheetah_uni,hexapod_omni,humanoidtrap";
  int episodes = 200, threads = 2, length = 100;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--tasks") tasks = next();
    else if (a == "--episodes") episodes = std::atoi(next().c_str());
    else if (a == "--threads") threads = std::atoi(next().c_str());
    else if (a == "--episode-length") length = std::atoi(next().c_str());
    else {
      std::fprintf(stderr,
                   "usage: qd-bench-physics [--tasks a,b] [--episodes N] [--threads T] "
                   "[--episode-length L]\n");
      return a == "--help" ? 0 : 2;
    }
  }
  if (episodes < 1 || threads < 1 || length < 1) {
    std::fprintf(stderr, "episodes, threads and episode length must be positive\n");
    return 2;
  }
  std::printf("%-16s %10s %10s %12s %10s %12s %8s %9s\n", "task", "eval/s 1T", "steps/s",
              "eval/s/core", "eval/s NT", "eval/s/core", "NT/1T", "pipe/bare");
  std::stringstream ss(tasks);
  std::string name;
  while (std::getline(ss, name, ',')) {
    const RobotTaskInfo* task = find_robot_task(name);
    if (!task) {
      std::fprintf(stderr, "unknown task %s\n", name.c_str());
      return 2;
    }
    config::TaskConfig cfg;
    cfg.set_name(name);
    cfg.mutable_robot()->set_episode_length(length);
    const RobotTaskParams params = robot_task_params(*task, cfg);
    run_pipeline(*task, params, 5, 1);  // warm-up
    const Timing one = run_pipeline(*task, params, episodes, 1);
    const Timing many = run_pipeline(*task, params, episodes, threads);
    const Timing bare = run_bare(*task, params, episodes);
    const double e1 = one.episodes / one.seconds, en = many.episodes / many.seconds;
    const double s1 = one.steps / one.seconds, sb = bare.steps / bare.seconds;
    std::printf("%-16s %10.1f %10.0f %12.1f %10.1f %12.1f %8.2f %8.1f%%\n", name.c_str(), e1, s1,
                e1, en, en / threads, en / e1, 100.0 * s1 / sb);
  }
  return 0;
}
