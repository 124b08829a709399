#include "common/tasks/robot_tasks.h"

#include <cmath>
#include <limits>

#include "common/config_error.h"
#include "common/tasks/policy_mlp.h"

namespace qdfleet {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::vector<RobotTaskInfo> make_tasks() {
  std::vector<RobotTaskInfo> t;
  // Ant observation: torso z, torso quaternion (w, x, y, z), 8 joint angles, torso linear
  // and angular velocity (world frame), 8 joint velocities = 27 values. Episode lengths are
  // the protocol of the paper each task's config reproduces: 100 steps for ant_omni and
  // ant_uni (Lim et al.), 250 for anttrap (the MEMES reference), 250 for walker2d_uni (Lim
  // et al.), 1,000 for halfcheetah_uni and humanoidtrap (PBT-ME, the only paper with them).
  RobotTaskInfo ant;
  ant.robot = RobotKind::kAnt;
  ant.controller = ControllerKind::kMlp;
  ant.obs_dim = 27;
  ant.action_dim = 8;
  ant.default_episode_length = 100;
  ant.survive_bonus = 1.0;
  ant.ctrl_cost = 0.5;

  RobotTaskInfo omni = ant;
  omni.name = "ant_omni";  // QDax excludes the position from the observation
  omni.forward_weight = 0.0;
  omni.descriptor = DescriptorKind::kFinalXY;
  omni.descriptor_lower = {-30, -30};
  omni.descriptor_upper = {30, 30};
  omni.offset_per_step = 3.0;
  t.push_back(omni);

  RobotTaskInfo uni = ant;
  uni.name = "ant_uni";
  uni.forward_weight = 1.0;
  uni.descriptor = DescriptorKind::kFeetContact;
  uni.descriptor_lower = {0, 0, 0, 0};
  uni.descriptor_upper = {1, 1, 1, 1};
  uni.offset_per_step = 3.24;
  t.push_back(uni);

  RobotTaskInfo trap = ant;
  trap.name = "anttrap";
  trap.trap = true;
  trap.trap_obs = true;  // + (xy - (15, 0)) / (15, 8), as QDax's and the MEMES reference's
  trap.obs_dim = 29;
  trap.default_episode_length = 250;
  trap.forward_weight = 1.0;
  trap.descriptor = DescriptorKind::kFinalXY;
  trap.descriptor_lower = {0, -8};
  trap.descriptor_upper = {30, 8};
  trap.offset_per_step = 3.38;
  t.push_back(trap);

  // Walker2d and HalfCheetah observation (gym): root z, root pitch, 6 joint angles, then
  // root x/z velocity, pitch rate and 6 joint velocities = 17 values.
  RobotTaskInfo walker;
  walker.name = "walker2d_uni";
  walker.robot = RobotKind::kWalker2d;
  walker.controller = ControllerKind::kMlp;
  walker.obs_dim = 17;
  walker.action_dim = 6;
  walker.default_episode_length = 250;
  walker.forward_weight = 1.0;
  walker.survive_bonus = 1.0;
  walker.ctrl_cost = 1e-3;
  walker.descriptor = DescriptorKind::kFeetContact;
  walker.descriptor_lower = {0, 0};
  walker.descriptor_upper = {1, 1};
  walker.offset_per_step = 1.413;
  walker.default_init_noise = 0.005;  // gym's reset noise for Walker2d
  t.push_back(walker);

  RobotTaskInfo cheetah = walker;
  cheetah.name = "halfcheetah_uni";
  cheetah.robot = RobotKind::kHalfCheetah;
  cheetah.survive_bonus = 0.0;
  cheetah.ctrl_cost = 0.1;
  cheetah.offset_per_step = 9.231;
  cheetah.default_init_noise = 0.1;
  cheetah.default_episode_length = 1000;
  t.push_back(cheetah);

  // Hexapod: 18 joints, open-loop sinusoids; no observation.
  RobotTaskInfo hexapod;
  hexapod.name = "hexapod_omni";
  hexapod.robot = RobotKind::kHexapod;
  hexapod.controller = ControllerKind::kSinusoid;
  hexapod.action_dim = 18;
  // MEMES A.3.2 and its reference: 12 independent joints (coxa and femur of each leg; the
  // tibia mirrors the femur), 250 control steps (5 s at 0.02 s), final (x, y) in [-2, 2]^2.
  hexapod.independent_joints = 12;
  hexapod.default_episode_length = 250;
  hexapod.reward = RewardKind::kCircleHeading;
  hexapod.descriptor = DescriptorKind::kFinalXY;
  hexapod.descriptor_lower = {-2, -2};
  hexapod.descriptor_upper = {2, 2};
  hexapod.prestep_descriptors = false;  // MEMES A.3.2: the position after T seconds
  hexapod.offset_total = kPi;  // the heading error is at most pi
  t.push_back(hexapod);

  // Humanoid observation (gym's Humanoid without the cinert/cvel/qfrc/cfrc terms): torso
  // z, torso quaternion (w, x, y, z), 17 joint angles, torso linear and angular velocity
  // (world frame), 17 joint velocities = 45. humanoidtrap, as QDax's: no position in the
  // observation, the centre of mass's velocity in the reward; PBT-ME's 1,000 steps (15 s).
  RobotTaskInfo humanoid;
  humanoid.name = "humanoidtrap";
  humanoid.robot = RobotKind::kHumanoid;
  humanoid.controller = ControllerKind::kMlp;
  humanoid.trap = true;
  humanoid.obs_dim = 45;
  humanoid.action_dim = 17;
  humanoid.default_episode_length = 1000;
  humanoid.com_velocity = true;
  humanoid.forward_weight = 1.25;
  humanoid.survive_bonus = 5.0;
  humanoid.ctrl_cost = 0.01;
  humanoid.descriptor = DescriptorKind::kFinalXY;
  humanoid.descriptor_lower = {0, -8};
  humanoid.descriptor_upper = {30, 8};
  humanoid.offset_per_step = 0.0;  // the reward is positive: +5 a healthy step
  humanoid.default_init_noise = 0.01;  // gym's reset noise for Humanoid
  t.push_back(humanoid);
  return t;
}

}  // namespace

const std::vector<RobotTaskInfo>& robot_tasks() {
  static const std::vector<RobotTaskInfo> tasks = make_tasks();
  return tasks;
}

const RobotTaskInfo* find_robot_task(const std::string& name) {
  for (const auto& t : robot_tasks())
    if (t.name == name) return &t;
  return nullptr;
}

bool robot_task_is_mdp(const RobotTaskInfo& info) {
  return info.controller == ControllerKind::kMlp && info.reward == RewardKind::kLocomotion;
}

int robot_genotype_dim(const RobotTaskInfo& info, const RobotTaskParams& params) {
  if (info.controller == ControllerKind::kSinusoid)
    return kSinusoidGenesPerJoint * info.independent_joints;
  return MlpPolicy(info.obs_dim, info.action_dim, params.hidden, params.head).parameter_count();
}

RobotTaskParams robot_task_params(const RobotTaskInfo& info, const config::TaskConfig& config) {
  const config::RobotTask& r = config.robot();
  RobotTaskParams p;
  p.episode_length =
      r.episode_length() > 0 ? static_cast<int>(r.episode_length()) : info.default_episode_length;
  if (p.episode_length > 100000)
    throw ConfigError("task.robot.episode_length must be at most 100000");
  p.uncertain = r.uncertain();
  p.init_noise = r.has_init_noise() ? r.init_noise() : info.default_init_noise;
  if (!(p.init_noise >= 0 && p.init_noise <= 1))
    throw ConfigError("task.robot.init_noise must be in [0, 1]");
  if (r.has_genotype_bound()) {
    p.genotype_bound = r.genotype_bound();
    if (!(p.genotype_bound > 0 && std::isfinite(p.genotype_bound)))
      throw ConfigError("task.robot.genotype_bound must be finite and > 0 (unset: no bound)");
  }
  if (r.hidden_sizes_size() > 0) {
    if (info.controller != ControllerKind::kMlp)
      throw ConfigError("task.robot.hidden_sizes: " + info.name +
                        " has an open-loop controller, not a policy network");
    if (r.hidden_sizes_size() > 8) throw ConfigError("task.robot.hidden_sizes: at most 8 layers");
    p.hidden.clear();
    for (uint32_t h : r.hidden_sizes()) {
      if (h < 1 || h > 4096) throw ConfigError("task.robot.hidden_sizes entries must be in [1, 4096]");
      p.hidden.push_back(static_cast<int>(h));
    }
  }
  if (r.policy_head() == config::RobotTask::TANH_GAUSSIAN) {
    if (info.controller != ControllerKind::kMlp)
      throw ConfigError("task.robot.policy_head: " + info.name +
                        " has an open-loop controller, not a policy network");
    p.head = PolicyHead::kTanhGaussian;
  }
  return p;
}

TaskSpec robot_task_spec(const config::TaskConfig& config) {
  const RobotTaskInfo* info = find_robot_task(config.name());
  if (info == nullptr) throw ConfigError("unknown physics task '" + config.name() + "'");
  if (config.has_arm() || config.has_function())
    throw ConfigError(std::string(config.has_arm() ? "task.arm: options of the arm"
                                                   : "task.function: options of the benchmark functions") +
                      "; task '" + info->name + "' takes task.robot");
  const RobotTaskParams p = robot_task_params(*info, config);
  TaskSpec spec;
  spec.name = info->name;
  spec.genotype_dim = robot_genotype_dim(*info, p);
  const float bound = p.genotype_bound > 0 ? static_cast<float>(p.genotype_bound)
                                           : std::numeric_limits<float>::infinity();
  spec.genotype_lower = Eigen::VectorXf::Constant(spec.genotype_dim, -bound);
  spec.genotype_upper = Eigen::VectorXf::Constant(spec.genotype_dim, bound);
  if (info->controller == ControllerKind::kSinusoid) {
    // Amplitudes and phases in [-1, 1] span the joints' ranges (MEMES reference).
    spec.init_lower = Eigen::VectorXf::Constant(spec.genotype_dim, -1.0f);
    spec.init_upper = Eigen::VectorXf::Constant(spec.genotype_dim, 1.0f);
  } else {
    MlpPolicy(info->obs_dim, info->action_dim, p.hidden, p.head).init_box(spec.init_lower, spec.init_upper);
  }
  spec.init_lower = spec.init_lower.cwiseMax(spec.genotype_lower);
  spec.init_upper = spec.init_upper.cwiseMin(spec.genotype_upper);
  spec.descriptor_dim = static_cast<int>(info->descriptor_lower.size());
  spec.descriptor_lower =
      Eigen::Map<const Eigen::VectorXd>(info->descriptor_lower.data(), spec.descriptor_dim);
  spec.descriptor_upper =
      Eigen::Map<const Eigen::VectorXd>(info->descriptor_upper.data(), spec.descriptor_dim);
  spec.qd_offset = info->offset_per_step * p.episode_length + info->offset_total;
  spec.episode_length = p.episode_length;
  if (robot_task_is_mdp(*info))
    spec.mdp = {info->obs_dim, info->action_dim, p.episode_length, p.hidden, spec.descriptor_dim,
                p.head == PolicyHead::kTanhGaussian};
  return spec;
}

}  // namespace qdfleet
