#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/config_error.h"
#include "common/tasks/policy_mlp.h"
#include "common/tasks/robot_tasks.h"
#include "common/tasks/task_spec.h"
#include "worker/evaluators/evaluator_registry.h"
#include "worker/evaluators/robot_evaluator.h"
#include "worker/physics/robot_model.h"

namespace qdfleet {
namespace {

double body_mass(const RobotModel& m, const std::string& name) {
  for (const Body& b : m.bodies)
    if (b.name == name) return mass_properties(b).mass;
  ADD_FAILURE() << "no body " << name;
  return 0;
}

TEST(RobotModels, AntMassesAndLengthsAreMuJoCos) {
  const RobotModel m = ant_model();
  ASSERT_EQ(m.num_joints(), 8);
  ASSERT_EQ(m.feet.size(), 4u);
  // density 5: sphere r 0.25 plus four aux capsules; hip and ankle capsules r 0.08.
  EXPECT_NEAR(body_mass(m, "torso"), 0.48388, 1e-4);
  EXPECT_NEAR(body_mass(m, "hip_1"), 0.039158, 1e-5);
  EXPECT_NEAR(body_mass(m, "ankle_3"), 0.067592, 1e-5);
  EXPECT_NEAR(total_mass(m), 0.48388 + 4 * (0.039158 + 0.067592), 1e-4);
  for (int i = 1; i <= 8; ++i) {
    const double want = (i % 2 == 1 ? 0.2 : 0.4) * std::sqrt(2.0);
    EXPECT_NEAR(m.bodies[i].geoms[0].length(), want, 1e-12) << m.bodies[i].name;
  }
}

TEST(RobotModels, Walker2dMassesAndLengthsAreMuJoCos) {
  const RobotModel m = walker2d_model();
  ASSERT_EQ(m.num_joints(), 6);
  EXPECT_NEAR(body_mass(m, "torso"), 3.66519, 1e-4);
  EXPECT_NEAR(body_mass(m, "thigh"), 4.05789, 1e-4);
  EXPECT_NEAR(body_mass(m, "leg_left"), 2.78136, 1e-4);
  EXPECT_NEAR(body_mass(m, "foot"), 3.16673, 1e-4);
  const double lengths[7] = {0.4, 0.45, 0.5, 0.2, 0.45, 0.5, 0.2};
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(m.bodies[i].geoms[0].length(), lengths[i], 1e-12);
}

TEST(RobotModels, HalfCheetahWeighs14kgWithMuJoCoProportions) {
  const RobotModel m = halfcheetah_model();
  ASSERT_EQ(m.num_joints(), 6);
  EXPECT_NEAR(total_mass(m), 14.0, 1e-9);
  EXPECT_NEAR(body_mass(m, "torso"), 6.2502, 1e-3);
  EXPECT_NEAR(body_mass(m, "bthigh"), 1.5435, 1e-3);
  EXPECT_NEAR(body_mass(m, "ffoot"), 0.8845, 1e-3);
  EXPECT_NEAR(m.bodies[0].geoms[0].length(), 1.0, 1e-12);
}

TEST(RobotModels, HexapodHas18JointsAndSixFeet) {
  const RobotModel m = hexapod_model();
  EXPECT_EQ(m.num_joints(), 18);
  EXPECT_EQ(m.feet.size(), 6u);
  EXPECT_NEAR(body_mass(m, "body"), 1.5, 1e-9);
}

TEST(RobotModels, HumanoidMassesAndLengthsAreMuJoCos) {
  const RobotModel m = humanoid_model();
  ASSERT_EQ(m.num_joints(), 17);  // gym's 17 actuators
  ASSERT_EQ(m.feet.size(), 2u);
  // Density 1000, capsule = cylinder + two hemispheres. Torso: capsule r 0.07 (0.14 long),
  // head sphere r 0.09, upper waist capsule r 0.06 (0.12 long).
  EXPECT_NEAR(body_mass(m, "torso"), 8.9075, 1e-3);
  EXPECT_NEAR(body_mass(m, "lwaist"), 2.2619, 1e-3);
  EXPECT_NEAR(body_mass(m, "pelvis"), 6.6162, 1e-3);
  EXPECT_NEAR(body_mass(m, "right_thigh"), 4.7518, 1e-3);
  EXPECT_NEAR(body_mass(m, "left_thigh"), 4.7518, 1e-3);
  // Shin capsule r 0.049 (0.3 long) plus the welded foot sphere r 0.075.
  EXPECT_NEAR(body_mass(m, "right_shin"), 2.7557 + 1.7671, 1e-3);
  EXPECT_NEAR(body_mass(m, "left_upper_arm"), 1.6611, 1e-3);
  // Lower arm capsule r 0.031 plus the hand sphere r 0.04.
  EXPECT_NEAR(body_mass(m, "right_lower_arm"), 0.9615 + 0.2681, 1e-3);
  // Seven light links (abdomen z, hips x and z, shoulders 1) of 10 g between the hinges.
  int light = 0;
  for (const Body& b : m.bodies)
    if (b.geoms.empty()) {
      ++light;
      EXPECT_NEAR(mass_properties(b).mass, 0.01, 1e-12) << b.name;
    }
  EXPECT_EQ(light, 7);
  EXPECT_NEAR(total_mass(m), 42.186, 2e-3);
  auto length = [&](const std::string& name) {
    for (const Body& b : m.bodies)
      if (b.name == name) return b.geoms[0].length();
    ADD_FAILURE() << "no body " << name;
    return 0.0;
  };
  EXPECT_NEAR(length("right_thigh"), std::sqrt(0.01 * 0.01 + 0.34 * 0.34), 1e-12);
  EXPECT_NEAR(length("left_shin"), 0.3, 1e-12);
  EXPECT_NEAR(length("right_upper_arm"), 0.16 * std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(length("left_lower_arm"), 0.16 * std::sqrt(3.0), 1e-12);
  // Torso frame at z 1.4, feet spheres at z 0.182 (the robot starts 0.107 m above ground).
  EXPECT_NEAR(m.bodies[0].geoms[0].from.z(), 1.4, 1e-12);
  for (int f : m.feet) EXPECT_NEAR(m.bodies[f].geoms[1].from.z(), 0.182, 1e-12);
  // gym's gears times its control range 0.4: hip y 120 N m, knee 80, arm joints 10.
  for (const Body& b : m.bodies) {
    if (b.name == "right_thigh") { EXPECT_NEAR(b.gear, 120, 1e-9); }
    if (b.name == "left_shin") { EXPECT_NEAR(b.gear, 80, 1e-9); }
    if (b.name == "left_lower_arm") { EXPECT_NEAR(b.gear, 10, 1e-9); }
  }
}

TEST(MlpPolicy, ParameterCountAndLayout) {
  MlpPolicy p(27, 8);
  EXPECT_EQ(p.parameter_count(), 27 * 64 + 64 + 64 * 64 + 64 + 64 * 8 + 8);
  std::vector<float> g(p.parameter_count(), 0.0f);
  std::vector<float> obs(27, 1.0f), act(8);
  ASSERT_TRUE(p.load(g.data()));
  p.forward(obs.data(), act.data());
  for (float a : act) EXPECT_EQ(a, 0.0f);
  // The last gene is the raw bias of the last action.
  g.back() = 0.25f;
  ASSERT_TRUE(p.load(g.data()));
  p.forward(obs.data(), act.data());
  EXPECT_FLOAT_EQ(act[7], std::tanh(0.25f));
  EXPECT_EQ(act[6], 0.0f);
  // The weight from input 3 to hidden unit 0 of layer 1 sits at offset 3. One path through
  // ReLU hidden layers: input 3 -> h1[0] -> h2[0] -> action 0.
  std::fill(g.begin(), g.end(), 0.0f);
  obs.assign(27, 0.0f);
  obs[3] = 2.0f;
  g[3] = 0.5f;
  const int l2 = 27 * 64 + 64;  // layer 2 starts here
  g[l2 + 0] = 1.5f;             // h1[0] -> h2[0]
  const int l3 = l2 + 64 * 64 + 64;
  g[l3 + 0] = 0.3f;  // h2[0] -> action 0
  ASSERT_TRUE(p.load(g.data()));
  p.forward(obs.data(), act.data());
  EXPECT_FLOAT_EQ(act[0], std::tanh(0.3f * 1.5f * 0.5f * 2.0f));
  // ReLU: a negative pre-activation stops the path.
  g[3] = -0.5f;
  ASSERT_TRUE(p.load(g.data()));
  p.forward(obs.data(), act.data());
  EXPECT_EQ(act[0], 0.0f);
}

TEST(MlpPolicy, InitialisationBoxIsLeCunUniformWeightsAndZeroBiases) {
  MlpPolicy p(29, 8, {256, 256});
  Eigen::VectorXf lo, hi;
  p.init_box(lo, hi);
  ASSERT_EQ(lo.size(), p.parameter_count());
  // Layer 1: 256 x 29 weights within +-sqrt(3 / 29), then 256 zero biases.
  EXPECT_FLOAT_EQ(hi[0], std::sqrt(3.0f / 29.0f));
  EXPECT_FLOAT_EQ(lo[256 * 29 - 1], -std::sqrt(3.0f / 29.0f));
  EXPECT_EQ(lo[256 * 29], 0.0f);
  EXPECT_EQ(hi[256 * 29 + 255], 0.0f);
  // Layer 2's weights: fan_in 256.
  EXPECT_FLOAT_EQ(hi[256 * 29 + 256], std::sqrt(3.0f / 256.0f));
  // The output layer's biases close the vector.
  EXPECT_EQ(hi[p.parameter_count() - 1], 0.0f);
  EXPECT_FLOAT_EQ(hi[p.parameter_count() - 9], std::sqrt(3.0f / 256.0f));
}

TEST(MlpPolicy, NonFiniteGenotypeIsRejected) {
  MlpPolicy p(17, 6);
  std::vector<float> g(p.parameter_count(), 0.1f);
  g[100] = std::nanf("");
  EXPECT_FALSE(p.load(g.data()));
}

// The reward terms and QD-score offsets written out from their sources, not from the
// code's tables: gym's and Brax's reward weights (forward velocity weight, healthy reward,
// control cost) and QDax's reward_offset table (ant_omni 3.0, ant_uni 3.24, anttrap 3.38,
// walker2d_uni 1.413, halfcheetah_uni 9.231, humanoid 0) times each paper's episode
// length; the hexapod's heading error is at most pi.
TEST(RobotTasks, RewardWeightsAndOffsetsAreTheReferences) {
  struct Want {
    const char* name;
    double forward, survive, ctrl, offset;
    int length;
  };
  const Want want[] = {{"ant_omni", 0.0, 1.0, 0.5, 3.0 * 100, 100},
                       {"ant_uni", 1.0, 1.0, 0.5, 3.24 * 100, 100},
                       {"anttrap", 1.0, 1.0, 0.5, 3.38 * 250, 250},
                       {"walker2d_uni", 1.0, 1.0, 1e-3, 1.413 * 250, 250},
                       {"halfcheetah_uni", 1.0, 0.0, 0.1, 9.231 * 1000, 1000},
                       {"humanoidtrap", 1.25, 5.0, 0.01, 0.0, 1000}};
  for (const Want& w : want) {
    const RobotTaskInfo& t = *find_robot_task(w.name);
    EXPECT_DOUBLE_EQ(t.forward_weight, w.forward) << w.name;
    EXPECT_DOUBLE_EQ(t.survive_bonus, w.survive) << w.name;
    EXPECT_DOUBLE_EQ(t.ctrl_cost, w.ctrl) << w.name;
    EXPECT_EQ(t.default_episode_length, w.length) << w.name;
    config::TaskConfig c;
    c.set_name(w.name);
    EXPECT_NEAR(make_task_spec(c).qd_offset, w.offset, 1e-9) << w.name;
  }
  config::TaskConfig c;
  c.set_name("hexapod_omni");
  EXPECT_NEAR(make_task_spec(c).qd_offset, 3.14159265358979, 1e-12);
  EXPECT_EQ(find_robot_task("hexapod_omni")->default_episode_length, 250);
}

TEST(RobotTasks, SpecsMatchEvaluatorsAndOffsets) {
  for (const RobotTaskInfo& t : robot_tasks()) {
    config::TaskConfig c;
    c.set_name(t.name);
    const TaskSpec spec = robot_task_spec(c);
    RobotEvaluator eval(c);
    EXPECT_EQ(spec.genotype_dim, eval.genotype_dim()) << t.name;
    EXPECT_EQ(spec.descriptor_dim, eval.descriptor_dim()) << t.name;
    EXPECT_EQ(eval.episode().task().obs_dim, t.obs_dim) << t.name;
    EXPECT_DOUBLE_EQ(spec.qd_offset,
                     t.offset_per_step * t.default_episode_length + t.offset_total);
    // Through the task table, as the master and the workers find it.
    EXPECT_EQ(make_task_spec(c).genotype_dim, spec.genotype_dim) << t.name;
    EXPECT_EQ(make_evaluator(c)->genotype_dim(), spec.genotype_dim) << t.name;
    c.mutable_robot()->set_episode_length(40);
    EXPECT_DOUBLE_EQ(robot_task_spec(c).qd_offset, t.offset_per_step * 40 + t.offset_total);
  }
  {
    // humanoidtrap, as QDax's: 45 inputs (no position), 17 actions, offset 0, PBT-ME's
    // 1,000 steps.
    config::TaskConfig c;
    c.set_name("humanoidtrap");
    const TaskSpec spec = robot_task_spec(c);
    EXPECT_EQ(spec.genotype_dim, 45 * 64 + 64 + 64 * 64 + 64 + 64 * 17 + 17);
    EXPECT_DOUBLE_EQ(spec.qd_offset, 0.0);
    EXPECT_EQ(find_robot_task("humanoidtrap")->default_episode_length, 1000);
    EXPECT_EQ(spec.descriptor_lower, Eigen::Vector2d(0, -8));
    EXPECT_EQ(spec.descriptor_upper, Eigen::Vector2d(30, 8));
  }
  config::TaskConfig c;
  c.set_name("ant_omni");  // QDax's: no position in the observation
  EXPECT_EQ(make_task_spec(c).genotype_dim, 27 * 64 + 64 + 64 * 64 + 64 + 64 * 8 + 8);
  c.set_name("anttrap");  // + the normalised position, as QDax and the MEMES reference
  EXPECT_EQ(make_task_spec(c).genotype_dim, 29 * 64 + 64 + 64 * 64 + 64 + 64 * 8 + 8);
  c.set_name("ant_omni");
  EXPECT_DOUBLE_EQ(make_task_spec(c).qd_offset, 300.0);
  c.set_name("hexapod_omni");
  EXPECT_EQ(make_task_spec(c).genotype_dim, 24);  // coxa and femur amplitude and phase, 6 legs
  c.set_name("ant_uni");
  c.mutable_robot()->set_init_noise(-1);
  EXPECT_THROW(make_task_spec(c), ConfigError);
}

TEST(RobotTasks, PolicyGenotypesAreRawUnboundedParametersOfTheConfiguredNetwork) {
  config::TaskConfig c;
  c.set_name("ant_uni");
  TaskSpec spec = make_task_spec(c);
  EXPECT_TRUE(std::isinf(spec.genotype_lower[0]) && spec.genotype_lower[0] < 0);
  EXPECT_TRUE(std::isinf(spec.genotype_upper[0]) && spec.genotype_upper[0] > 0);
  Eigen::VectorXf lo, hi;
  MlpPolicy(27, 8).init_box(lo, hi);
  EXPECT_EQ(spec.init_lower, lo);
  EXPECT_EQ(spec.init_upper, hi);
  // PBT-ME's 256-256 networks, and a safety bound.
  c.mutable_robot()->add_hidden_sizes(256);
  c.mutable_robot()->add_hidden_sizes(256);
  c.mutable_robot()->set_genotype_bound(10);
  spec = make_task_spec(c);
  EXPECT_EQ(spec.genotype_dim, 27 * 256 + 256 + 256 * 256 + 256 + 256 * 8 + 8);
  EXPECT_EQ(spec.genotype_upper[0], 10.0f);
  EXPECT_EQ(make_evaluator(c)->genotype_dim(), spec.genotype_dim);
  // Options a task cannot use, and bad values, name their field.
  auto error_of = [](const config::TaskConfig& t) {
    try {
      make_task_spec(t);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  config::TaskConfig hex;
  hex.set_name("hexapod_omni");
  hex.mutable_robot()->add_hidden_sizes(64);
  EXPECT_NE(error_of(hex).find("task.robot.hidden_sizes"), std::string::npos);
  c.mutable_robot()->set_genotype_bound(0);
  EXPECT_NE(error_of(c).find("task.robot.genotype_bound"), std::string::npos);
  c.mutable_robot()->clear_genotype_bound();
  c.mutable_robot()->set_hidden_sizes(0, 0);
  EXPECT_NE(error_of(c).find("task.robot.hidden_sizes"), std::string::npos);
}

}  // namespace
}  // namespace qdfleet
