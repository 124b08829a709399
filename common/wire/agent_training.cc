#include "common/wire/agent_training.h"

#include <algorithm>
#include <cmath>

#include "common/sha256.h"
#include "common/wire/own_address.h"
#include "common/wire/transport.h"

namespace qdfleet {

namespace agent_training {

std::string digest_of(const std::string& bytes) { return hex(sha256(bytes)); }

std::string buffer_after(const std::string& base, const std::string& transitions) {
  return digest_of(base + transitions);
}

bool is_digest(const std::string& s) {
  return s.size() == 64 && std::all_of(s.begin(), s.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

int64_t piece_bytes(int max_bytes) { return std::max<int64_t>(1, max_bytes - 256); }

}  // namespace agent_training

std::vector<qdwire::agent_blob_t> blob_pieces(int64_t run_id, int32_t epoch, int8_t kind, const std::string& digest,
                                              const std::string& bytes, int max_bytes) {
  qdwire::agent_blob_t header{};
  header.utime = utime_now();
  header.run_id = run_id;
  header.epoch = epoch;
  header.kind = kind;
  header.digest = digest;
  return cut_into_pieces(header, bytes, max_bytes);
}

namespace {

// Strings of at most 16 GiB, pieces inside them.
bool piece_in(int64_t total, int64_t offset, int32_t n, size_t held) {
  return total >= 0 && total <= (int64_t{1} << 34) && offset >= 0 && n >= 0 && static_cast<size_t>(n) == held &&
         offset <= total && n <= total - offset && (n > 0 || total == 0);
}

bool name_or_empty(const std::string& s) { return s.empty() || agent_training::is_digest(s); }

}  // namespace

bool well_formed(const qdwire::agent_blob_t& p) {
  return p.kind >= qdwire::agent_blob_t::KIND_LEARNER && p.kind <= qdwire::agent_blob_t::KIND_TRANSITIONS &&
         agent_training::is_digest(p.digest) && piece_in(p.total, p.offset, p.n_bytes, p.bytes.size());
}

bool well_formed(const qdwire::train_unit_t& u) {
  auto sizes = [](int32_t n, const std::vector<int32_t>& v) {
    return n >= 0 && n <= 8 && v.size() == static_cast<size_t>(n) &&
           std::all_of(v.begin(), v.end(), [](int32_t h) { return h >= 1 && h <= 4096; });
  };
  if (!sizes(u.n_policy_hidden, u.policy_hidden) || !sizes(u.n_critic_hidden, u.critic_hidden)) return false;
  if (u.n_hyperparameters != static_cast<int32_t>(u.hyperparameters.size()) ||
      !std::all_of(u.hyperparameters.begin(), u.hyperparameters.end(), [](double v) { return std::isfinite(v); }))
    return false;
  const bool whole = u.base_id.empty();
  return u.agent >= 0 && u.generation >= 0 && (u.kind == 0 || u.kind == 1) && u.obs_dim >= 1 &&
         u.obs_dim <= 100000 && u.action_dim >= 1 && u.action_dim <= 100000 && u.state_dim >= 0 &&
         u.state_dim <= 100000 && u.batch_size >= 1 && u.batch_size <= 1000000 && std::isfinite(u.tau) && u.tau > 0 &&
         u.tau <= 1 && u.buffer_capacity >= 1 && u.buffer_capacity <= 100000000 && u.steps >= 0 &&
         u.steps <= 100000000 && u.piece_bytes >= 1024 && agent_training::is_digest(u.learner_digest) &&
         agent_training::is_digest(u.buffer_id) && name_or_empty(u.base_id) && name_or_empty(u.buffer_blob) &&
         (!whole || u.buffer_blob == u.buffer_id) && (u.reply_address.empty() || valid_own_address(u.reply_address));
}

bool well_formed(const qdwire::train_result_t& r) {
  using R = qdwire::train_result_t;
  if (r.worker_id.empty()) return false;
  if (r.status == R::STATUS_OK)
    return agent_training::is_digest(r.learner_digest) && r.n_missing == 0 && r.missing.empty() &&
           piece_in(r.total, r.offset, r.n_bytes, r.bytes.size()) && r.total > 0;
  if (r.status == R::STATUS_STALE)
    return r.n_bytes == 0 && r.bytes.empty() && r.n_missing >= 1 && r.n_missing <= agent_training::kMaxMissing &&
           r.missing.size() == static_cast<size_t>(r.n_missing) &&
           std::all_of(r.missing.begin(), r.missing.end(), agent_training::is_digest);
  return r.status == R::STATUS_BAD_UNIT && r.n_bytes == 0 && r.bytes.empty() && r.n_missing == 0;
}

}  // namespace qdfleet
