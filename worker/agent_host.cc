#include "worker/agent_host.h"

#include <stdexcept>

#include "common/wire/agent_training.h"
#include "common/learning/agent_unit.h"

namespace qdfleet {

namespace {
// Most strings assembled at once: a master sends a few per unit.
constexpr size_t kMaxAssemblies = 64;
}  // namespace

std::string AgentHost::add(const qdwire::agent_blob_t& p) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++clock_;
  if (held_.count(p.digest) > 0) return {};  // a copy of what is here
  if (static_cast<uint64_t>(p.total) > max_bytes_) return "a string larger than the agent cache";
  auto it = assembling_.find(p.digest);
  if (it == assembling_.end()) {
    if (assembling_.size() >= kMaxAssemblies) {  // the oldest goes: it was lost in part
      auto oldest = assembling_.begin();
      for (auto a = assembling_.begin(); a != assembling_.end(); ++a)
        if (a->second.started < oldest->second.started) oldest = a;
      assembling_bytes_ -= oldest->second.bytes.size();
      assembling_.erase(oldest);
    }
    it = assembling_.emplace(p.digest, Assembly{}).first;
    it->second.bytes.assign(static_cast<size_t>(p.total), '\0');
    it->second.started = clock_;
    assembling_bytes_ += static_cast<size_t>(p.total);
  }
  Assembly& a = it->second;
  if (static_cast<int64_t>(a.bytes.size()) != p.total) return "a piece of another length than its string's";
  if (a.offsets.insert(p.offset).second) {
    std::copy(p.bytes.begin(), p.bytes.end(), a.bytes.begin() + p.offset);
    a.received += p.n_bytes;
  }
  if (a.received < p.total) return {};
  const bool exact = a.received == p.total;
  std::string bytes = std::move(a.bytes);
  assembling_bytes_ -= static_cast<size_t>(p.total);
  assembling_.erase(it);
  if (!exact || agent_training::digest_of(bytes) != p.digest)
    return "a string whose bytes do not hash to its digest";
  held_[p.digest] = Entry{std::make_shared<const std::string>(std::move(bytes)), clock_};
  bytes_ += static_cast<size_t>(p.total);
  evict_to(max_bytes_);
  return {};
}

AgentHost::Bytes AgentHost::find(const std::string& name) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = held_.find(name);
  if (it == held_.end()) return nullptr;
  it->second.used = ++clock_;
  return it->second.bytes;
}

void AgentHost::keep(const std::string& name, Bytes bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (held_.count(name) > 0 || bytes->size() > max_bytes_) return;
  bytes_ += bytes->size();
  held_[name] = Entry{std::move(bytes), ++clock_};
  evict_to(max_bytes_);
}

void AgentHost::evict_to(size_t max_bytes) {
  while (bytes_ + assembling_bytes_ > max_bytes && !held_.empty()) {
    auto oldest = held_.begin();
    for (auto e = held_.begin(); e != held_.end(); ++e)
      if (e->second.used < oldest->second.used) oldest = e;
    bytes_ -= oldest->second.bytes->size();
    held_.erase(oldest);
    ++evicted_;
  }
}

size_t AgentHost::bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bytes_;
}

uint64_t AgentHost::evicted() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return evicted_;
}

AgentHost::Trained AgentHost::train(const qdwire::train_unit_t& u) {
  Trained out;
  const Bytes learner = find(u.learner_digest);
  // A whole buffer's name is its digest (well_formed): it is found by its name.
  Bytes buffer = find(u.buffer_id), base, transitions;
  if (!buffer && !u.base_id.empty()) {
    base = find(u.base_id);
    if (!u.buffer_blob.empty()) transitions = find(u.buffer_blob);
  }
  if (!learner) out.missing.push_back(u.learner_digest);
  if (!buffer) {
    if (u.base_id.empty()) out.missing.push_back(u.buffer_id);
    else if (!base) out.missing.push_back(u.base_id);
    else if (!u.buffer_blob.empty() && !transitions) out.missing.push_back(u.buffer_blob);
  }
  if (!out.missing.empty()) return out;

  Agent agent(agent_shape_of(u), agent_hyperparameters_of(u), 0);
  agent.load_learner(*learner);
  if (buffer) {
    agent.buffer().load(*buffer);
  } else {
    agent.buffer().load(*base);
    if (transitions) agent.buffer().append(*transitions);
    const std::string name = transitions ? agent_training::buffer_after(u.base_id, u.buffer_blob) : u.base_id;
    if (name != u.buffer_id) throw std::runtime_error("the unit's buffer name is not its base's with its transitions");
    keep(u.buffer_id, std::make_shared<const std::string>(agent.buffer().save()));
  }
  agent.train(0, u.steps, static_cast<uint64_t>(u.key));
  out.learner = agent.save_learner();
  out.digest = agent_training::digest_of(out.learner);
  keep(out.digest, std::make_shared<const std::string>(out.learner));
  return out;
}

}  // namespace qdfleet
