#include "common/learning/trajectory.h"

namespace qdfleet {

std::vector<Trajectory> split_trajectories(const std::vector<float>& rows, const TrajectoryShape& shape,
                                           const std::vector<int32_t>& steps,
                                           const std::vector<uint8_t>& terminated) {
  const size_t width = static_cast<size_t>(shape.row_width());
  const int od = shape.obs_dim, ad = shape.action_dim, sd = shape.state_dim;
  std::vector<Trajectory> out(steps.size());
  size_t at = 0;
  for (size_t i = 0; i < steps.size(); ++i) {
    const int n = steps[i];
    Trajectory& t = out[i];
    t.obs.resize(od, n > 0 ? n + 1 : 0);
    t.states.resize(sd, n > 0 ? n + 1 : 0);
    t.actions.resize(ad, n);
    t.rewards.resize(n);
    t.terminated = terminated[i] != 0;
    for (int s = 0; n > 0 && s <= n; ++s, at += width) {
      t.obs.col(s) = Eigen::Map<const Eigen::VectorXf>(rows.data() + at, od);
      t.states.col(s) = Eigen::Map<const Eigen::VectorXf>(rows.data() + at + od + ad + 1, sd);
      if (s == n) continue;
      t.actions.col(s) = Eigen::Map<const Eigen::VectorXf>(rows.data() + at + od, ad);
      t.rewards[s] = rows[at + od + ad];
    }
  }
  return out;
}

}  // namespace qdfleet
