// The shape of an MDP task's recorded transitions. One row of a trajectory stream
// (proto/lcm/trajectory_chunk_t.lcm) holds an observation, the action taken from it, the
// step's reward and the state descriptor of the observed state (QDax's state_desc: the
// feet contacts of a feet-contact task, the root (x, y) of a final-position task), which
// QD-PG's diversity reward scores.
#pragma once

namespace qdfleet {

struct TrajectoryShape {
  int obs_dim = 0, action_dim = 0, state_dim = 0;
  bool empty() const { return obs_dim == 0; }
  int row_width() const { return obs_dim + action_dim + 1 + state_dim; }
  bool operator==(const TrajectoryShape& o) const {
    return obs_dim == o.obs_dim && action_dim == o.action_dim && state_dim == o.state_dim;
  }
  bool operator!=(const TrajectoryShape& o) const { return !(*this == o); }
};

}  // namespace qdfleet
