#include "worker/training_handler.h"

#include <algorithm>
#include <exception>
#include <utility>

#include "common/wire/agent_training.h"

namespace qdfleet {

std::vector<qdwire::train_result_t> TrainingHandler::train(const qdwire::train_unit_t& unit,
                                                           const std::string& worker_id) {
  qdwire::train_result_t r{};
  r.run_id = unit.run_id;
  r.epoch = unit.epoch;
  r.unit_id = unit.unit_id;
  r.worker_id = worker_id;
  std::vector<qdwire::train_result_t> answers;
  try {
    AgentHost::Trained trained = agents_.train(unit);
    if (!trained.missing.empty()) {
      r.status = qdwire::train_result_t::STATUS_STALE;
      trained.missing.resize(std::min<size_t>(trained.missing.size(), agent_training::kMaxMissing));
      r.missing = std::move(trained.missing);
      r.n_missing = static_cast<int32_t>(r.missing.size());
      ++stale_;
      answers.push_back(std::move(r));
    } else {
      // The trained learner in pieces, each a whole answer.
      r.status = qdwire::train_result_t::STATUS_OK;
      r.learner_digest = trained.digest;
      answers = cut_into_pieces(r, trained.learner, unit.piece_bytes);
      ++agents_trained_;
    }
  } catch (const std::exception& e) {
    r.status = qdwire::train_result_t::STATUS_BAD_UNIT;
    r.error = e.what();
    answers.push_back(std::move(r));
  }
  return answers;
}

}  // namespace qdfleet
