#include <gtest/gtest.h>

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

#include "common/config_error.h"
#include "common/rng.h"
#include "common/tasks/task_spec.h"
#include "common/tasks/evaluator.h"
#include "worker/evaluators/robot_evaluator.h"
#include "worker/physics/episode.h"

namespace qdfleet {
namespace {

config::TaskConfig task_config(const std::string& name, bool uncertain = false) {
  config::TaskConfig c;
  c.set_name(name);
  c.mutable_robot()->set_uncertain(uncertain);
  return c;
}

// `n` initial genotypes of the task (uniform in its initialisation box), scaled by `scale`.
std::vector<float> random_genotypes(const RobotTaskInfo& t, int n, uint64_t key, float scale = 1.0f) {
  config::TaskConfig c;
  c.set_name(t.name);
  const TaskSpec spec = make_task_spec(c);
  const int dim = spec.genotype_dim;
  std::vector<float> g(static_cast<size_t>(dim) * n);
  Rng rng(key);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < dim; ++k)
      g[static_cast<size_t>(i) * dim + k] =
          scale * (spec.init_lower[k] + (spec.init_upper[k] - spec.init_lower[k]) *
                                            static_cast<float>(rng.uniform()));
  return g;
}

const char* const kMlpTasks[] = {"ant_omni",        "ant_uni",     "anttrap", "walker2d_uni",
                                 "halfcheetah_uni", "humanoidtrap"};
const char* const kAllTasks[] = {"ant_omni",        "ant_uni",      "anttrap",     "walker2d_uni",
                                 "halfcheetah_uni", "hexapod_omni", "humanoidtrap"};

TEST(RobotEpisode, ZeroActionStaysFiniteAndHealthyOrTerminatesAsDefined) {
  for (const char* name : kMlpTasks) {
    const RobotTaskInfo& t = *find_robot_task(name);
    RobotEpisode ep(t, robot_task_params(t, task_config(name)));
    std::vector<float> g(ep.genotype_dim(), 0.0f);
    EpisodeTrace trace;
    const EpisodeResult r = ep.run(g.data(), 0, &trace);
    ASSERT_TRUE(r.valid) << name;
    EXPECT_TRUE(std::isfinite(r.fitness)) << name;
    if (t.robot == RobotKind::kAnt) {
      // The Ant settles on its legs and stays healthy: 1.0 per step, no control cost.
      EXPECT_FALSE(r.terminated) << name;
      const int length = ep.params().episode_length;
      EXPECT_EQ(r.steps, length);
      EXPECT_NEAR(r.fitness, length * t.survive_bonus, 1.0) << name;
      for (const auto& p : trace.root) EXPECT_GT(p.z(), 0.2);
    } else if (r.terminated) {
      EXPECT_FALSE(trace.healthy[r.steps - 1]) << name;
      for (int s = 0; s + 1 < r.steps; ++s) EXPECT_TRUE(trace.healthy[s]) << name;
    } else {
      EXPECT_EQ(r.steps, ep.params().episode_length) << name;
    }
  }
}

// One test per task (each a few seconds), so ctest can spread them over cores.
class RandomPolicies : public ::testing::TestWithParam<const char*> {};

TEST_P(RandomPolicies, GiveFiniteResultsInsideTheBounds) {
  const char* name = GetParam();
  config::TaskConfig c = task_config(name);
  c.mutable_robot()->set_genotype_bound(3.0);
  RobotEvaluator eval(c);
  const RobotTaskInfo& t = eval.episode().task();
  const int n = 200, d = eval.descriptor_dim();
  const auto g = random_genotypes(t, n, 11, 3.0f);
  std::vector<int64_t> seeds(n, 0);
  std::vector<double> f(n), desc(static_cast<size_t>(n) * d);
  std::vector<uint8_t> v(n);
  eval.evaluate(g.data(), n, seeds.data(), f.data(), desc.data(), v.data(), nullptr);
  int valid = 0;
  for (int i = 0; i < n; ++i) {
    ASSERT_TRUE(std::isfinite(f[i])) << name;
    valid += v[i];
    for (int k = 0; k < d; ++k) {
      const double x = desc[static_cast<size_t>(i) * d + k];
      ASSERT_TRUE(std::isfinite(x));
      EXPECT_GE(x, t.descriptor_lower[k]) << name;
      EXPECT_LE(x, t.descriptor_upper[k]) << name;
    }
  }
  EXPECT_GE(valid, n * 95 / 100) << name << ": too many blow-ups";
}

INSTANTIATE_TEST_SUITE_P(AllTasks, RandomPolicies, ::testing::ValuesIn(kAllTasks),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                           return std::string(info.param);
                         });

TEST(RobotEpisode, ContactFractionsAreFractionsOfCountedSteps) {
  for (const char* name : {"ant_uni", "walker2d_uni", "halfcheetah_uni"}) {
    const RobotTaskInfo& t = *find_robot_task(name);
    RobotEpisode ep(t, robot_task_params(t, task_config(name)));
    const auto g = random_genotypes(t, 5, 3);
    for (int i = 0; i < 5; ++i) {
      EpisodeTrace trace;
      const EpisodeResult r = ep.run(g.data() + static_cast<size_t>(i) * ep.genotype_dim(), 0, &trace);
      ASSERT_TRUE(r.valid);
      for (int k = 0; k < ep.descriptor_dim(); ++k) {
        double sum = 0;
        for (int s = 0; s < r.steps; ++s) sum += trace.contacts[s][k];
        EXPECT_DOUBLE_EQ(r.descriptor[k], sum / r.steps) << name;
        EXPECT_GE(r.descriptor[k], 0.0);
        EXPECT_LE(r.descriptor[k], 1.0);
      }
    }
  }
}

TEST(RobotEpisode, RecordedRowsCarryTheStateDescriptorOfTheObservedState) {
  // Row s holds the state before step s + 1: the state after step s (the trace's root
  // s - 1; its contacts s - 1, or s where the task reads contacts before the step), the reset
  // state for row 0; the last row the state after the last counted step.
  for (const char* name : {"ant_uni", "ant_omni", "walker2d_uni"}) {
    const RobotTaskInfo& t = *find_robot_task(name);
    RobotEpisode ep(t, robot_task_params(t, task_config(name)));
    const auto g = random_genotypes(t, 1, 11);
    EpisodeTrace trace;
    TrajectoryRecord record;
    const EpisodeResult r = ep.run(g.data(), 0, &trace, &record);
    ASSERT_TRUE(r.valid) << name;
    const int sd = ep.descriptor_dim();
    const int width = t.obs_dim + t.action_dim + 1 + sd;
    ASSERT_EQ(record.rows.size(), static_cast<size_t>(r.steps + 1) * width) << name;
    const bool feet = t.descriptor == DescriptorKind::kFeetContact;
    const int lag = t.prestep_descriptors ? 0 : 1;
    for (int row = 1; row < r.steps; ++row) {
      const float* state = record.rows.data() + static_cast<size_t>(row) * width + t.obs_dim + t.action_dim + 1;
      for (int k = 0; k < sd; ++k) {
        const double expected = feet ? trace.contacts[row - lag][k] : trace.root[row - 1][k];
        EXPECT_FLOAT_EQ(state[k], static_cast<float>(expected)) << name << " row " << row << " k " << k;
      }
    }
    const float* last = record.rows.data() + static_cast<size_t>(r.steps) * width + t.obs_dim + t.action_dim + 1;
    for (int k = 0; k < sd && (!feet || lag == 1); ++k)
      EXPECT_FLOAT_EQ(last[k], static_cast<float>(feet ? trace.contacts[r.steps - 1][k] : trace.root[r.steps - 1][k]))
          << name;
    const float* first = record.rows.data() + t.obs_dim + t.action_dim + 1;
    if (!feet) {
      EXPECT_NEAR(first[0], 0.0f, 1e-3) << name;  // the start
    }
  }
}

TEST(RobotEpisode, ExploringEpisodesRecordTheirNoisyActionsAndDependOnTheSeedOnly) {
  // An exploring episode's recorded actions are the policy's own plus the exploration noise
  // (clipped), drawn from the episode seed: the same seed gives the same episode, another
  // seed another one, and exploration 0 is the evaluation.
  const RobotTaskInfo& t = *find_robot_task("walker2d_uni");
  RobotEpisode ep(t, robot_task_params(t, task_config("walker2d_uni")));
  const auto g = random_genotypes(t, 1, 21);
  TrajectoryRecord plain, a, b, other;
  const EpisodeResult rp = ep.run(g.data(), 5, nullptr, &plain);
  const EpisodeResult ra = ep.run(g.data(), 5, nullptr, &a, 0.2f);
  const EpisodeResult rb = ep.run(g.data(), 5, nullptr, &b, 0.2f);
  ep.run(g.data(), 6, nullptr, &other, 0.2f);
  ASSERT_TRUE(rp.valid && ra.valid);
  EXPECT_EQ(a.rows, b.rows);
  EXPECT_EQ(ra.fitness, rb.fitness);
  EXPECT_NE(a.rows, plain.rows);
  EXPECT_NE(a.rows, other.rows);
  // Row 0: the same observation; the action differs from the policy's by noise of scale 0.2.
  MlpPolicy policy(t.obs_dim, t.action_dim, {64, 64});
  ASSERT_TRUE(policy.load(g.data()));
  std::vector<float> act(t.action_dim);
  policy.forward(a.rows.data(), act.data());
  double moved = 0;
  for (int k = 0; k < t.action_dim; ++k) {
    const float recorded = a.rows[t.obs_dim + k];
    EXPECT_LE(std::abs(recorded), 1.0f);
    EXPECT_LT(std::abs(recorded - act[k]), 5 * 0.2f + 1e-6f);
    moved += std::abs(recorded - act[k]);
    EXPECT_FLOAT_EQ(plain.rows[t.obs_dim + k], act[k]);
  }
  EXPECT_GT(moved, 0);
}

TEST(RobotEpisode, ATanhGaussianPolicyIsEvaluatedAtTanhOfItsLoc) {
  // The SAC head's genotype runs the same episode as a deterministic policy made of its loc
  // rows, as long as it does not explore.
  const RobotTaskInfo& t = *find_robot_task("halfcheetah_uni");
  config::TaskConfig c = task_config("halfcheetah_uni");
  c.mutable_robot()->set_policy_head(config::RobotTask::TANH_GAUSSIAN);
  const TaskSpec spec = make_task_spec(c);
  ASSERT_TRUE(spec.mdp.tanh_gaussian);
  RobotEpisode sac(t, robot_task_params(t, c));
  RobotEpisode td3(t, robot_task_params(t, task_config("halfcheetah_uni")));
  ASSERT_EQ(sac.genotype_dim(), spec.genotype_dim);
  std::vector<float> g(static_cast<size_t>(spec.genotype_dim));
  Rng rng(4);
  for (int k = 0; k < spec.genotype_dim; ++k)
    g[k] = spec.init_lower[k] + (spec.init_upper[k] - spec.init_lower[k]) * static_cast<float>(rng.uniform());
  // The deterministic genotype: the same layers, the last one's loc rows and biases only.
  const int a = t.action_dim, h = 64;
  const size_t hidden_part = static_cast<size_t>(spec.genotype_dim) - (2 * a * h + 2 * a);
  std::vector<float> loc(g.begin(), g.begin() + static_cast<std::ptrdiff_t>(hidden_part));
  loc.insert(loc.end(), g.begin() + hidden_part, g.begin() + hidden_part + a * h);
  loc.insert(loc.end(), g.begin() + hidden_part + 2 * a * h, g.begin() + hidden_part + 2 * a * h + a);
  ASSERT_EQ(static_cast<int>(loc.size()), td3.genotype_dim());
  const EpisodeResult rs = sac.run(g.data(), 0), rd = td3.run(loc.data(), 0);
  ASSERT_TRUE(rs.valid && rd.valid);
  EXPECT_EQ(rs.fitness, rd.fitness);
  EXPECT_EQ(rs.descriptor, rd.descriptor);
  // The head is refused by an open-loop task.
  config::TaskConfig hexapod = task_config("hexapod_omni");
  hexapod.mutable_robot()->set_policy_head(config::RobotTask::TANH_GAUSSIAN);
  EXPECT_THROW(make_task_spec(hexapod), ConfigError);
}

TEST(RobotEpisode, AntAtRestTouchesTheGroundWithAllFeet) {
  const RobotTaskInfo& t = *find_robot_task("ant_uni");
  RobotEpisode ep(t, robot_task_params(t, task_config("ant_uni")));
  std::vector<float> g(ep.genotype_dim(), 0.0f);
  const EpisodeResult r = ep.run(g.data(), 0);
  for (double c : r.descriptor) EXPECT_GT(c, 0.8);
}

TEST(RobotEpisode, FitnessAndDescriptorStopAtTheFirstTermination) {
  // Random Walker2d policies fall within the episode: fitness sums the rewards up to and
  // including the first unhealthy step, the descriptor averages those steps only.
  const RobotTaskInfo& t = *find_robot_task("walker2d_uni");
  RobotEpisode ep(t, robot_task_params(t, task_config("walker2d_uni")));
  const auto g = random_genotypes(t, 10, 5);
  int terminated = 0;
  for (int i = 0; i < 10; ++i) {
    EpisodeTrace trace;
    const EpisodeResult r = ep.run(g.data() + static_cast<size_t>(i) * ep.genotype_dim(), 0, &trace);
    ASSERT_TRUE(r.valid);
    if (!r.terminated) continue;
    ++terminated;
    int first = 0;
    while (trace.healthy[first]) ++first;
    EXPECT_EQ(r.steps, first + 1);
    double sum = 0;
    for (int s = 0; s <= first; ++s) sum += trace.reward[s];
    EXPECT_DOUBLE_EQ(r.fitness, sum);
    // The untraced run stops at the same point with the same result.
    const EpisodeResult q = ep.run(g.data() + static_cast<size_t>(i) * ep.genotype_dim(), 0);
    EXPECT_EQ(q.fitness, r.fitness);
    EXPECT_EQ(q.descriptor, r.descriptor);
  }
  EXPECT_GT(terminated, 0);
  // Final-position descriptors take the position before the last counted step (QDax's
  // pre-step state), that is after the one before it; the hexapod's, after the last.
  const RobotTaskInfo& a = *find_robot_task("ant_omni");
  RobotEpisode ant(a, robot_task_params(a, task_config("ant_omni")));
  const auto ga = random_genotypes(a, 1, 9);
  EpisodeTrace trace;
  const EpisodeResult r = ant.run(ga.data(), 0, &trace);
  ASSERT_GE(r.steps, 2);
  EXPECT_DOUBLE_EQ(r.descriptor[0], trace.root[r.steps - 2].x());
  EXPECT_DOUBLE_EQ(r.descriptor[1], trace.root[r.steps - 2].y());
  const RobotTaskInfo& h = *find_robot_task("hexapod_omni");
  RobotEpisode hex(h, robot_task_params(h, task_config("hexapod_omni")));
  const auto gh = random_genotypes(h, 1, 9);
  const EpisodeResult rh = hex.run(gh.data(), 0, &trace);
  EXPECT_DOUBLE_EQ(rh.descriptor[0], std::clamp(trace.root[rh.steps - 1].x(), -2.0, 2.0));
}

TEST(RobotEpisode, NonFiniteOrHugeGenotypesNeverCrash) {
  for (const char* name : kAllTasks) {
    RobotEvaluator eval(task_config(name));
    const int gd = eval.genotype_dim();
    std::vector<float> g(3 * static_cast<size_t>(gd), 0.5f);
    g[1] = std::numeric_limits<float>::quiet_NaN();
    for (int k = gd; k < 2 * gd; ++k) g[k] = 1e30f;
    g[2 * gd + 2] = std::numeric_limits<float>::infinity();
    int64_t seeds[3] = {1, 2, 3};
    double f[3], d[3 * 4];
    uint8_t v[3];
    eval.evaluate(g.data(), 3, seeds, f, d, v, nullptr);
    EXPECT_EQ(v[0], 0) << name;
    EXPECT_EQ(v[2], 0) << name;
    for (double x : f) EXPECT_TRUE(std::isfinite(x));
  }
}

TEST(RobotEpisode, TrapWallsBlockARobotDrivenStraightAtThem) {
  for (const char* name : {"ant_uni", "anttrap"}) {
    const RobotTaskInfo& t = *find_robot_task(name);
    RobotEpisode ep(t, robot_task_params(t, task_config(name)));
    ep.reset_world(0);
    PhysicsWorld& w = ep.world();
    // The torso pushed along +x at 3 m/s for 6 s. Forced on, its servo-stiffened legs can
    // climb the 1 m wall, but only by lifting the torso out of the healthy range (z < 1),
    // which ends an episode: while healthy it stays in front of the back wall.
    double healthy_x = 0;
    for (int s = 0; s < 600; ++s) {
      btMultiBody* mb = w.multibody();
      btVector3 v = mb->getBaseVel();
      mb->setBaseVel(btVector3(3.0, 0.0, v.z()));
      w.step();
      const Eigen::Vector3d p = w.root_position();
      if (p.z() > 0.2 && p.z() < 1.0) healthy_x = std::max(healthy_x, p.x());
    }
    if (t.trap)
      EXPECT_LT(healthy_x, 12.0) << "the back wall (axis at x 12, radius 0.5) stops the torso";
    else
      EXPECT_GT(healthy_x, 14.0) << "nothing stops the torso without the trap";
  }
}

// An open-loop trot found by a hill climb over sinusoid actions (amplitude, phase, offset
// per joint at 3.11 Hz): with MuJoCo's actuation (gear 150, armature 1, damping 1) the Ant
// runs 1.6 m/s (more than 1.5), so in the 250 steps of the anttrap protocol (12.5 s) it can
// travel 20 m, enough to go round the trap; in 5 s it could not.
TEST(RobotEpisode, AnOpenLoopTrotRunsTheAntAtMoreThanOneAndAHalfMetresASecond) {
  const RobotTaskInfo& t = *find_robot_task("ant_uni");
  RobotEpisode ep(t, robot_task_params(t, task_config("ant_uni")));
  const double frequency = 3.1095;
  const double gait[8][3] = {{0.0000, 1.4622, -0.1993}, {1.0587, 5.0721, -0.0370},
                             {1.0737, 0.1692, 0.1047},  {1.0767, 3.0470, -0.2736},
                             {1.3851, 6.0843, 0.6745},  {0.5720, 6.5382, -0.7028},
                             {0.0000, 4.7939, -0.8833}, {0.0385, 3.7187, 0.8049}};
  const RobotEpisode::ActionFn trot = [&](int step, const float*, float* a) {
    const double time = step * 0.05;
    for (int j = 0; j < 8; ++j)
      a[j] = static_cast<float>(gait[j][2] + gait[j][0] * std::sin(2 * M_PI * frequency * time + gait[j][1]));
  };
  EpisodeTrace trace;
  const EpisodeResult r = ep.run_actions(trot, 0, &trace);
  ASSERT_TRUE(r.valid);
  EXPECT_FALSE(r.terminated);
  const double speed = trace.root.back().x() / (r.steps * 0.05);
  EXPECT_GT(speed, 1.5);
  EXPECT_LT(speed, 2.5);
}

// The trap is passable within the protocol's episode: the torso dragged at the trot's
// 1.6 m/s along a path round the side wall, (0, 0) -> (6, 4.5) -> (13, 4.5), is never
// stopped by the walls and ends past the trap's back wall within anttrap's 250 steps.
TEST(RobotEpisode, TheAntTrapCanBePassedWithinItsEpisodeAtTheAntsSpeed) {
  const RobotTaskInfo& t = *find_robot_task("anttrap");
  RobotEpisode ep(t, robot_task_params(t, task_config("anttrap")));
  ASSERT_EQ(ep.params().episode_length, 250);
  ep.reset_world(0);
  PhysicsWorld& w = ep.world();
  const Eigen::Vector2d waypoints[] = {{6.0, 4.5}, {13.0, 4.5}};
  const double speed = 1.6, dt = ep.setup().world.dt;
  const int physics_steps = ep.params().episode_length * ep.setup().substeps;
  size_t next = 0;
  int arrived_at = -1;
  for (int s = 0; s < physics_steps && arrived_at < 0; ++s) {
    const Eigen::Vector3d p = w.root_position();
    Eigen::Vector2d to = waypoints[next] - p.head<2>();
    if (to.norm() < 0.05 && ++next == 2) arrived_at = s;
    if (arrived_at >= 0) break;
    to = (waypoints[next] - p.head<2>()).normalized() * speed;
    btMultiBody* mb = w.multibody();
    mb->setBaseVel(btVector3(to.x(), to.y(), mb->getBaseVel().z()));
    w.step();
    EXPECT_GT(w.root_position().z(), 0.2);
    EXPECT_LT(w.root_position().z(), 1.0);
  }
  ASSERT_GE(arrived_at, 0) << "the path was blocked";
  EXPECT_LT(arrived_at * dt, 250 * 0.05);
  EXPECT_GT(w.root_position().x(), 12.5);
}

TEST(RobotEpisode, HumanoidTrapWallsAre3mNearerAndBlockAHumanoidPushedAtThem) {
  const auto ant = ant_trap_walls(), humanoid = humanoid_trap_walls();
  ASSERT_EQ(ant.size(), humanoid.size());
  for (size_t i = 0; i < ant.size(); ++i) {
    EXPECT_EQ(humanoid[i].a - ant[i].a, Eigen::Vector3d(-3, 0, 0));
    EXPECT_EQ(humanoid[i].b - ant[i].b, Eigen::Vector3d(-3, 0, 0));
    EXPECT_EQ(humanoid[i].radius, ant[i].radius);
  }
  // The torso dragged along +x at 3 m/s for 3.6 s (the humanoid falls over on the way):
  // with the trap it stays in front of the back wall (centre x 9, radius 0.5); without it
  // it travels about 11 m.
  const RobotSetup setup = robot_setup(*find_robot_task("humanoidtrap"));
  ASSERT_EQ(setup.world.obstacles.size(), 3u);
  for (bool trap : {true, false}) {
    WorldOptions options = setup.world;
    if (!trap) options.obstacles.clear();
    PhysicsWorld w(setup.model, options);
    w.reset();
    for (int s = 0; s < 1200; ++s) {
      btMultiBody* mb = w.multibody();
      const btVector3 v = mb->getBaseVel();
      mb->setBaseVel(btVector3(3.0, 0.0, v.z()));
      w.step();
      ASSERT_TRUE(w.sane());
    }
    const double x = w.root_position().x();
    if (trap)
      EXPECT_LT(x, 9.0 - 0.3) << "the back wall of the trap stops the torso";
    else
      EXPECT_GT(x, 10.0) << "nothing stops the torso without the trap";
  }
}

// Runs `n` genotypes through a fresh evaluator in the given order.
void evaluate_order(const config::TaskConfig& c, const std::vector<float>& g,
                    const std::vector<int64_t>& seeds, const std::vector<int>& order,
                    std::vector<double>& f, std::vector<double>& d) {
  RobotEvaluator eval(c);
  const int gd = eval.genotype_dim(), dd = eval.descriptor_dim();
  f.assign(seeds.size(), 0);
  d.assign(seeds.size() * dd, 0);
  for (int i : order) {
    uint8_t v;
    eval.evaluate(g.data() + static_cast<size_t>(i) * gd, 1, &seeds[i], &f[i], &d[i * dd], &v, nullptr);
  }
}

TEST(RobotEpisode, BitIdenticalAcrossThreadsOrdersAndResets) {
  for (const char* name : {"ant_uni", "walker2d_uni", "hexapod_omni", "humanoidtrap"}) {
    for (bool uncertain : {false, true}) {
      const config::TaskConfig c = task_config(name, uncertain);
      const RobotTaskInfo& t = *find_robot_task(name);
      const int n = 6;
      const auto g = random_genotypes(t, n, 21);
      const std::vector<int64_t> seeds = {1, 2, 3, 4, 5, 6};
      std::vector<double> f1, d1, f2, d2, f3, d3;
      evaluate_order(c, g, seeds, {0, 1, 2, 3, 4, 5}, f1, d1);
      std::thread other([&] { evaluate_order(c, g, seeds, {5, 3, 1, 0, 2, 4}, f2, d2); });
      other.join();
      // One evaluator per candidate: a freshly built world every time.
      f3.assign(n, 0);
      d3.assign(d1.size(), 0);
      const int dd = static_cast<int>(d1.size()) / n;
      for (int i = 0; i < n; ++i) {
        std::vector<double> fi, di;
        evaluate_order(c, g, seeds, {i}, fi, di);
        f3[i] = fi[i];
        for (int k = 0; k < dd; ++k) d3[i * dd + k] = di[i * dd + k];
      }
      for (int i = 0; i < n; ++i) {
        EXPECT_EQ(f1[i], f2[i]) << name << " " << i;
        EXPECT_EQ(f1[i], f3[i]) << name << " " << i;
      }
      EXPECT_EQ(d1, d2);
      EXPECT_EQ(d1, d3);
    }
  }
}

TEST(RobotEpisode, UncertainVariantDependsOnTheSeedOnly) {
  const config::TaskConfig c = task_config("ant_omni", true);
  RobotEvaluator eval(c);
  const RobotTaskInfo& t = eval.episode().task();
  auto g = random_genotypes(t, 1, 2);
  g.insert(g.end(), g.begin(), g.end());
  g.insert(g.end(), g.begin(), g.begin() + eval.genotype_dim());
  int64_t seeds[3] = {7, 7, 8};
  double f[3], d[6];
  uint8_t v[3];
  eval.evaluate(g.data(), 3, seeds, f, d, v, nullptr);
  EXPECT_EQ(f[0], f[1]);
  EXPECT_NE(f[0], f[2]);
  // The deterministic task ignores the seed.
  RobotEvaluator plain(task_config("ant_omni"));
  plain.evaluate(g.data(), 3, seeds, f, d, v, nullptr);
  EXPECT_EQ(f[0], f[2]);
}

}  // namespace
}  // namespace qdfleet
