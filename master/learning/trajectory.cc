#include "master/learning/trajectory.h"

namespace qdfleet {

std::vector<Trajectory> split_trajectories(const std::vector<float>& rows, int obs_dim, int action_dim,
                                           const std::vector<int32_t>& steps,
                                           const std::vector<uint8_t>& terminated) {
  const size_t width = static_cast<size_t>(obs_dim + action_dim + 1);
  std::vector<Trajectory> out(steps.size());
  size_t at = 0;
  for (size_t i = 0; i < steps.size(); ++i) {
    const int n = steps[i];
    Trajectory& t = out[i];
    t.obs.resize(obs_dim, n > 0 ? n + 1 : 0);
    t.actions.resize(action_dim, n);
    t.rewards.resize(n);
    t.terminated = terminated[i] != 0;
    for (int s = 0; n > 0 && s <= n; ++s, at += width) {
      t.obs.col(s) = Eigen::Map<const Eigen::VectorXf>(rows.data() + at, obs_dim);
      if (s == n) continue;
      t.actions.col(s) = Eigen::Map<const Eigen::VectorXf>(rows.data() + at + obs_dim, action_dim);
      t.rewards[s] = rows[at + obs_dim + action_dim];
    }
  }
  return out;
}

}  // namespace qdfleet
