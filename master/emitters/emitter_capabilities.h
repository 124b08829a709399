// What only some emitters do, each a small interface that an emitter opts into by deriving
// from it beside Emitter. The master and the checkpoint ask with capability<C>(emitter),
// which is null for an emitter without it; an emitter with none of them is just an Emitter.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "master/emitters/emitter.h"

namespace qdfleet {

class PolicyGradientWork;  // master/emitters/policy_gradient.h
class TrainingWork;        // common/learning/training_work.h

// The capability C of `emitter`, or null.
template <class C>
C* capability(Emitter& emitter) {
  return dynamic_cast<C*>(&emitter);
}
template <class C>
const C* capability(const Emitter& emitter) {
  return dynamic_cast<const C*>(&emitter);
}

// tell() needs the evaluations' trajectories (the deep-RL emitters): the master asks the
// workers for those of every batch that wants them (CandidateBatch::trajectories_wanted).
class LearnsFromTrajectories {
 public:
  virtual ~LearnsFromTrajectories() = default;
};

// State too large for a checkpoint's message, which protobuf limits to 2 GiB (PBT's replay
// buffers): byte strings the checkpoint keeps beside the state, in order.
class HasAttachments {
 public:
  virtual ~HasAttachments() = default;
  virtual std::vector<std::string> save_attachments() const = 0;
  // The attachments saved with the state, given after load_state (always, none included).
  // Throws ConfigError when they do not belong to it.
  virtual void load_attachments(const std::vector<std::string_view>& attachments) = 0;
};

// Policy-gradient children (PGA-ME, QD-PG) that ask() may leave to the caller
// (take_policy_gradient_work(); its batch holds each child's parent in the child's place
// until PolicyGradientWork::write_children() puts them in). The master defers them to spread
// them over the workers (scheduler.policy_gradients_on_workers).
class DefersPolicyGradients {
 public:
  virtual ~DefersPolicyGradients() = default;
  void defer_policy_gradients(bool defer) { defer_ = defer; }
  // The work the last ask() left, if any (once).
  std::shared_ptr<PolicyGradientWork> take_policy_gradient_work() { return std::move(work_); }

 protected:
  // How ask() hands its children over: null when it computes them itself.
  std::function<void(std::shared_ptr<PolicyGradientWork>)> policy_gradient_deferral() {
    if (!defer_) return {};
    return [this](std::shared_ptr<PolicyGradientWork> w) { work_ = std::move(w); };
  }

 private:
  bool defer_ = false;
  std::shared_ptr<PolicyGradientWork> work_;
};

// Agent training (PBT, PBT-ME) that tell() may leave to the caller, who must finish it
// (TrainingWork::apply()) before the next ask() or save_state(). The master defers it to
// spread it over the workers (scheduler.agents_on_workers).
class DefersTraining {
 public:
  virtual ~DefersTraining() = default;
  void defer_training(bool defer) { defer_ = defer; }
  // The training the last tell() left, if any (once).
  std::shared_ptr<TrainingWork> take_training_work() { return std::move(work_); }

 protected:
  bool training_deferred() const { return defer_; }
  // How tell() hands its training over when it is deferred.
  void leave_training(std::shared_ptr<TrainingWork> work) { work_ = std::move(work); }

 private:
  bool defer_ = false;
  std::shared_ptr<TrainingWork> work_;
};

}  // namespace qdfleet
