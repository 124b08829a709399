#include "common/learning/training_work.h"

#include <algorithm>
#include <stdexcept>

namespace qdfleet {

TrainingWork::TrainingWork(std::vector<Agent>& agents, AgentShape shape, std::vector<Job> jobs,
                           std::vector<int> buffer_origins, std::vector<int64_t> added_before)
    : agents_(agents),
      shape_(std::move(shape)),
      jobs_(std::move(jobs)),
      origins_(std::move(buffer_origins)),
      added_before_(std::move(added_before)),
      state_(new std::atomic<uint8_t>[jobs_.size()]),
      learners_(jobs_.size()) {
  for (size_t i = 0; i < jobs_.size(); ++i) state_[i] = kOpen;
}

void TrainingWork::train_in_place(int i) {
  uint8_t open = kOpen;
  if (!state_[static_cast<size_t>(i)].compare_exchange_strong(open, kClaimed))
    throw std::logic_error("training: job " + std::to_string(i) + " trained twice in place");
  const Job& j = job(i);
  agents_[static_cast<size_t>(j.agent)].train(0, j.steps, j.key);
  state_[static_cast<size_t>(i)] = kDone;
}

std::string TrainingWork::train_copy(int i) const {
  const Job& j = job(i);
  Agent copy = agents_[static_cast<size_t>(j.agent)];
  // Step k is keyed by k alone, so the steps may be taken in pieces.
  for (int first = 0; first < j.steps; first += kStepsPerCheck) {
    if (done(i)) return {};
    copy.train(first, std::min(kStepsPerCheck, j.steps - first), j.key);
  }
  return done(i) ? std::string() : copy.save_learner();
}

bool TrainingWork::set_learner(int i, std::string learner) {
  uint8_t open = kOpen;
  if (!state_[static_cast<size_t>(i)].compare_exchange_strong(open, kClaimed)) return false;
  learners_[static_cast<size_t>(i)] = std::move(learner);
  state_[static_cast<size_t>(i)] = kDone;
  return true;
}

bool TrainingWork::complete() const {
  for (size_t i = 0; i < jobs_.size(); ++i)
    if (state_[i].load() != kDone) return false;
  return true;
}

void TrainingWork::apply() {
  for (size_t i = 0; i < jobs_.size(); ++i) {
    if (learners_[i].empty()) continue;
    const int a = jobs_[i].agent;
    try {
      agents_[static_cast<size_t>(a)].load_learner(learners_[i]);
    } catch (const std::runtime_error& e) {
      throw std::runtime_error("training: the learner of agent " + std::to_string(a) + " does not load: " + e.what());
    }
    learners_[i].clear();
  }
}

}  // namespace qdfleet
