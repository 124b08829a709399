#include "common/learning/td3.h"

#include <stdexcept>

#include "common/rng.h"
#include "common/sha256.h"
#include "common/learning/td3_losses.h"
#include "common/learning/learner_bytes.h"

namespace qdfleet {

namespace {

void soft_update(Eigen::VectorXf& target, const Eigen::VectorXf& online, float tau) {
  target = tau * online + (1.0f - tau) * target;
}

// Sub-streams of a training step's key.
enum : uint64_t { kBatchDraw = 1, kTargetNoise = 2 };

}  // namespace

Eigen::MatrixXf critic_inputs(const Eigen::MatrixXf& obs, const Eigen::MatrixXf& actions) {
  Eigen::MatrixXf in(obs.rows() + actions.rows(), obs.cols());
  in.topRows(obs.rows()) = obs;
  in.bottomRows(actions.rows()) = actions;
  return in;
}

Td3::Td3(int obs_dim, int action_dim, Td3Settings settings, uint64_t init_key)
    : obs_dim_(obs_dim),
      action_dim_(action_dim),
      settings_(std::move(settings)),
      policy_(policy_network(obs_dim, settings_.policy_hidden, action_dim)),
      critic_(critic_network(obs_dim, action_dim, settings_.critic_hidden)) {
  if (settings_.policy_delay < 1 || settings_.batch_size < 1)
    throw std::invalid_argument("TD3: policy_delay and batch_size must be at least 1");
  auto init = [](const nn::Mlp<float>& net, uint64_t key) {
    Vector p(net.parameter_count());
    Rng rng(key);
    net.initialise(p.data(), [&rng] { return rng.uniform(); });
    return p;
  };
  actor_ = init(policy_, derive_key(init_key, 1));
  critic1_ = init(critic_, derive_key(init_key, 2));
  critic2_ = init(critic_, derive_key(init_key, 3));
  target_actor_ = actor_;
  target_critic1_ = critic1_;
  target_critic2_ = critic2_;
  actor_adam_ = nn::Adam<float>(policy_.parameter_count(), static_cast<float>(settings_.greedy_learning_rate));
  critic1_adam_ = nn::Adam<float>(critic_.parameter_count(), static_cast<float>(settings_.critic_learning_rate));
  critic2_adam_ = nn::Adam<float>(critic_.parameter_count(), static_cast<float>(settings_.critic_learning_rate));
}

void Td3::adopt(const Vector& actor, const Vector& critic1, const Vector& critic2) {
  if (actor.size() != actor_.size() || critic1.size() != critic1_.size() || critic2.size() != critic2_.size())
    throw std::invalid_argument("TD3: adopted networks of another size");
  actor_ = target_actor_ = actor;
  critic1_ = target_critic1_ = critic1;
  critic2_ = target_critic2_ = critic2;
  actor_adam_ = nn::Adam<float>(policy_.parameter_count(), actor_adam_.learning_rate());
  critic1_adam_ = nn::Adam<float>(critic_.parameter_count(), critic1_adam_.learning_rate());
  critic2_adam_ = nn::Adam<float>(critic_.parameter_count(), critic2_adam_.learning_rate());
  steps_ = 0;
}

uint64_t Td3::state_bytes(int obs_dim, int action_dim, const Td3Settings& s) {
  const uint64_t policy = policy_network(obs_dim, s.policy_hidden, action_dim).parameter_count();
  const uint64_t critic = critic_network(obs_dim, action_dim, s.critic_hidden).parameter_count();
  return 4 * (4 * policy + 8 * critic);  // online, target and two moments each
}

void Td3::train_step(const ReplayBuffer& buffer, uint64_t key, const Relabel& relabel) {
  const int n = settings_.batch_size;
  TransitionBatch b = buffer.sample(n, derive_key(key, kBatchDraw));
  if (relabel) relabel(b);
  // Targets.
  nn::Mlp<float>::Tape tape;
  policy_.forward(target_actor_.data(), b.next_obs, tape);
  Eigen::MatrixXf noise(action_dim_, n);
  fill_normal(derive_key(key, kTargetNoise), 0, noise.data(), static_cast<size_t>(noise.size()));
  const float sigma = static_cast<float>(settings_.policy_noise);
  const float clip = static_cast<float>(settings_.noise_clip);
  noise = (sigma * noise).cwiseMax(-clip).cwiseMin(clip);
  const Eigen::MatrixXf next_actions = (tape.output() + noise).cwiseMax(-1.0f).cwiseMin(1.0f);
  const Eigen::MatrixXf next_inputs = critic_inputs(b.next_obs, next_actions);
  critic_.forward(target_critic1_.data(), next_inputs, tape);
  const Eigen::MatrixXf q1 = tape.output();
  critic_.forward(target_critic2_.data(), next_inputs, tape);
  const Eigen::RowVectorXf next_q = q1.cwiseMin(tape.output());
  const Eigen::VectorXf targets =
      static_cast<float>(settings_.reward_scaling) * b.rewards.array() +
      (1.0f - b.dones.array()) * static_cast<float>(settings_.discount) * next_q.transpose().array();
  // Critics.
  Vector g1 = Vector::Zero(critic_.parameter_count()), g2 = Vector::Zero(critic_.parameter_count());
  twin_critic_loss(critic_, critic1_.data(), critic2_.data(), critic_inputs(b.obs, b.actions), targets,
                   g1.data(), g2.data());
  critic1_adam_.step(critic1_.data(), g1.data());
  critic2_adam_.step(critic2_.data(), g2.data());
  // Greedy actor and targets, delayed.
  if (steps_ % settings_.policy_delay == 0) {
    Vector ga = Vector::Zero(policy_.parameter_count());
    policy_loss(policy_, critic_, actor_.data(), critic1_.data(), b.obs, ga.data());
    actor_adam_.step(actor_.data(), ga.data());
    const float tau = static_cast<float>(settings_.tau);
    soft_update(target_critic1_, critic1_, tau);
    soft_update(target_critic2_, critic2_, tau);
    soft_update(target_actor_, actor_, tau);
  }
  ++steps_;
}

Td3::Vector Td3::improve_policy(const Vector& policy, int steps, double learning_rate,
                                const ReplayBuffer& buffer, uint64_t key) const {
  return qdfleet::improve_policy(policy_improvement(steps, learning_rate, buffer), policy, key);
}

PolicyImprovement Td3::policy_improvement(int steps, double learning_rate, const ReplayBuffer& buffer) const {
  return {&policy_, &critic_, critic1_.data(), steps, learning_rate, settings_.batch_size, buffer.size(),
          [&buffer](int64_t slot) { return buffer.observation(slot); }};
}

namespace {

constexpr char kMagic[8] = {'q', 'd', 't', 'd', '3', 's', '1', '\0'};

}  // namespace

std::string Td3::save() const {
  using namespace learner_bytes;
  std::string out(kMagic, sizeof(kMagic));
  put_integer(out, steps_);
  for (const Vector* v : {&actor_, &target_actor_, &critic1_, &critic2_, &target_critic1_, &target_critic2_})
    put_vector(out, *v);
  put_adam(out, actor_adam_);
  put_adam(out, critic1_adam_);
  put_adam(out, critic2_adam_);
  return out;
}

void Td3::load(const std::string& bytes) {
  learner_bytes::Reader r(bytes, "TD3 state");
  r.magic(kMagic, sizeof(kMagic));
  const int64_t steps = r.integer();
  const int64_t np = policy_.parameter_count(), nc = critic_.parameter_count();
  Vector actor = r.vector(np), target_actor = r.vector(np), c1 = r.vector(nc), c2 = r.vector(nc),
         t1 = r.vector(nc), t2 = r.vector(nc);
  nn::Adam<float> aa = r.adam(actor_adam_, np), a1 = r.adam(critic1_adam_, nc), a2 = r.adam(critic2_adam_, nc);
  if (!r.done() || steps < 0) r.fail("trailing bytes or bad step count");
  steps_ = steps;
  actor_ = std::move(actor);
  target_actor_ = std::move(target_actor);
  critic1_ = std::move(c1);
  critic2_ = std::move(c2);
  target_critic1_ = std::move(t1);
  target_critic2_ = std::move(t2);
  actor_adam_ = aa;
  critic1_adam_ = a1;
  critic2_adam_ = a2;
}

std::string Td3::digest() const { return hex(sha256(save())); }

}  // namespace qdfleet
