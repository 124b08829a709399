#include "common/learning/sac.h"

#include <cmath>
#include <stdexcept>

#include "common/learning/sac_losses.h"
#include "common/learning/td3_losses.h"
#include "common/rng.h"
#include "common/sha256.h"
#include "common/learning/learner_bytes.h"
#include "common/learning/td3.h"

namespace qdfleet {

namespace {

// Sub-streams of a training step's key.
enum : uint64_t { kBatchDraw = 1, kTemperatureNoise = 2, kTargetNoise = 3, kPolicyNoise = 4 };

constexpr char kMagic[8] = {'q', 'd', 's', 'a', 'c', 's', '1', '\0'};

// obs -> hidden... -> (loc, raw scale), linear.
nn::Mlp<float> sac_policy_network(int obs_dim, const std::vector<int>& hidden, int action_dim) {
  std::vector<int> sizes{obs_dim};
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(2 * action_dim);
  return nn::Mlp<float>(sizes, nn::Output::kLinear);
}

Eigen::MatrixXf normal(uint64_t key, int rows, int cols) {
  Eigen::MatrixXf m(rows, cols);
  fill_normal(key, 0, m.data(), static_cast<size_t>(m.size()));
  return m;
}

}  // namespace

Sac::Sac(int obs_dim, int action_dim, SacSettings settings, uint64_t init_key)
    : obs_dim_(obs_dim),
      action_dim_(action_dim),
      settings_(std::move(settings)),
      target_entropy_(std::isnan(settings_.target_entropy) ? -0.5 * action_dim : settings_.target_entropy),
      policy_(sac_policy_network(obs_dim, settings_.policy_hidden, action_dim)),
      critic_(critic_network(obs_dim, action_dim, settings_.critic_hidden)) {
  if (settings_.batch_size < 1) throw std::invalid_argument("SAC: batch_size must be at least 1");
  if (!(settings_.initial_alpha > 0)) throw std::invalid_argument("SAC: initial_alpha must be positive");
  auto init = [](const nn::Mlp<float>& net, uint64_t key) {
    Vector p(net.parameter_count());
    Rng rng(key);
    net.initialise(p.data(), [&rng] { return rng.uniform(); });
    return p;
  };
  policy_params_ = init(policy_, derive_key(init_key, 1));
  critic1_ = init(critic_, derive_key(init_key, 2));
  critic2_ = init(critic_, derive_key(init_key, 3));
  target_critic1_ = critic1_;
  target_critic2_ = critic2_;
  log_alpha_ = Vector::Constant(1, static_cast<float>(std::log(settings_.initial_alpha)));
  policy_adam_ = nn::Adam<float>(policy_.parameter_count(), static_cast<float>(settings_.policy_learning_rate));
  critic1_adam_ = nn::Adam<float>(critic_.parameter_count(), static_cast<float>(settings_.critic_learning_rate));
  critic2_adam_ = nn::Adam<float>(critic_.parameter_count(), static_cast<float>(settings_.critic_learning_rate));
  alpha_adam_ = nn::Adam<float>(1, static_cast<float>(settings_.alpha_learning_rate));
}

void Sac::adopt(const Vector& policy, const Vector& critic1, const Vector& critic2, float log_alpha) {
  if (policy.size() != policy_params_.size() || critic1.size() != critic1_.size() || critic2.size() != critic2_.size())
    throw std::invalid_argument("SAC: adopted networks of another size");
  policy_params_ = policy;
  critic1_ = target_critic1_ = critic1;
  critic2_ = target_critic2_ = critic2;
  log_alpha_[0] = log_alpha;
  policy_adam_ = nn::Adam<float>(policy_.parameter_count(), policy_adam_.learning_rate());
  critic1_adam_ = nn::Adam<float>(critic_.parameter_count(), critic1_adam_.learning_rate());
  critic2_adam_ = nn::Adam<float>(critic_.parameter_count(), critic2_adam_.learning_rate());
  alpha_adam_ = nn::Adam<float>(1, alpha_adam_.learning_rate());
  steps_ = 0;
}

double Sac::alpha() const { return std::exp(static_cast<double>(log_alpha_[0])); }

uint64_t Sac::state_bytes(int obs_dim, int action_dim, const SacSettings& s) {
  const uint64_t policy = sac_policy_network(obs_dim, s.policy_hidden, action_dim).parameter_count();
  const uint64_t critic = critic_network(obs_dim, action_dim, s.critic_hidden).parameter_count();
  return 4 * (3 * policy + 8 * critic + 3);  // online and two moments; critics: online, target, moments
}

void Sac::train_step(const ReplayBuffer& buffer, uint64_t key) {
  // Every gradient of a step is taken at the state the step starts from (QDax), then the
  // optimisers step.
  const int n = settings_.batch_size;
  const TransitionBatch b = buffer.sample(n, derive_key(key, kBatchDraw));
  const float alpha = std::exp(log_alpha_[0]);
  nn::Mlp<float>::Tape tape;
  // Temperature.
  policy_.forward(policy_params_.data(), b.obs, tape);
  const TanhGaussianDraw<float> here =
      tanh_gaussian_draw<float>(tape.output(), normal(derive_key(key, kTemperatureNoise), action_dim_, n));
  float g_alpha = 0;
  sac_temperature_loss<float>(log_alpha_[0], here.log_prob, static_cast<float>(target_entropy_), &g_alpha);
  // Critics.
  policy_.forward(policy_params_.data(), b.next_obs, tape);
  const TanhGaussianDraw<float> next =
      tanh_gaussian_draw<float>(tape.output(), normal(derive_key(key, kTargetNoise), action_dim_, n));
  const Eigen::MatrixXf next_inputs = critic_inputs(b.next_obs, next.actions);
  critic_.forward(target_critic1_.data(), next_inputs, tape);
  const Eigen::MatrixXf q1 = tape.output();
  critic_.forward(target_critic2_.data(), next_inputs, tape);
  const Eigen::VectorXf targets = sac_critic_targets<float>(
      b.rewards, b.dones, q1, tape.output(), next.log_prob, alpha, static_cast<float>(settings_.discount),
      static_cast<float>(settings_.reward_scaling));
  Vector g1 = Vector::Zero(critic_.parameter_count()), g2 = Vector::Zero(critic_.parameter_count());
  twin_critic_loss(critic_, critic1_.data(), critic2_.data(), critic_inputs(b.obs, b.actions), targets, g1.data(),
                   g2.data());
  // QDax's critic loss is half the mean over both critics: a quarter of twin_critic_loss.
  g1 *= 0.25f;
  g2 *= 0.25f;
  // Policy.
  Vector gp = Vector::Zero(policy_.parameter_count());
  sac_actor_loss<float>(policy_, critic_, policy_params_.data(), critic1_.data(), critic2_.data(), b.obs,
                        normal(derive_key(key, kPolicyNoise), action_dim_, n), alpha, gp.data());
  alpha_adam_.step(log_alpha_.data(), &g_alpha);
  critic1_adam_.step(critic1_.data(), g1.data());
  critic2_adam_.step(critic2_.data(), g2.data());
  policy_adam_.step(policy_params_.data(), gp.data());
  const float tau = static_cast<float>(settings_.tau);
  target_critic1_ = tau * critic1_ + (1.0f - tau) * target_critic1_;
  target_critic2_ = tau * critic2_ + (1.0f - tau) * target_critic2_;
  ++steps_;
}

std::string Sac::save() const {
  using namespace learner_bytes;
  std::string out(kMagic, sizeof(kMagic));
  put_integer(out, steps_);
  for (const Vector* v : {&policy_params_, &critic1_, &critic2_, &target_critic1_, &target_critic2_, &log_alpha_})
    put_vector(out, *v);
  for (const nn::Adam<float>* a : {&policy_adam_, &critic1_adam_, &critic2_adam_, &alpha_adam_}) put_adam(out, *a);
  return out;
}

void Sac::load(const std::string& bytes) {
  learner_bytes::Reader r(bytes, "SAC state");
  r.magic(kMagic, sizeof(kMagic));
  const int64_t steps = r.integer();
  const int64_t np = policy_.parameter_count(), nc = critic_.parameter_count();
  Vector p = r.vector(np), c1 = r.vector(nc), c2 = r.vector(nc), t1 = r.vector(nc), t2 = r.vector(nc),
         la = r.vector(1);
  nn::Adam<float> ap = r.adam(policy_adam_, np), a1 = r.adam(critic1_adam_, nc), a2 = r.adam(critic2_adam_, nc),
                  aa = r.adam(alpha_adam_, 1);
  if (!r.done() || steps < 0) r.fail("trailing bytes or bad step count");
  steps_ = steps;
  policy_params_ = std::move(p);
  critic1_ = std::move(c1);
  critic2_ = std::move(c2);
  target_critic1_ = std::move(t1);
  target_critic2_ = std::move(t2);
  log_alpha_ = std::move(la);
  policy_adam_ = ap;
  critic1_adam_ = a1;
  critic2_adam_ = a2;
  alpha_adam_ = aa;
}

std::string Sac::digest() const { return hex(sha256(save())); }

}  // namespace qdfleet
