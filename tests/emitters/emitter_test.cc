// The emitter base: ask() and tell() time the algorithm's hooks, and time inside a
// NoveltyTimer counts as novelty instead of as ask or tell.
// ctest: qdfleet_emitters
#include <gtest/gtest.h>

#include <thread>

#include "master/archive/cell_locator.h"
#include "master/emitters/emitter.h"

namespace qdfleet {
namespace {

class SleepyEmitter final : public Emitter {
 public:
  double novelty_s = 0;  // slept inside a NoveltyTimer by each hook

 private:
  void nap() {
    const NoveltyTimer timer(*this);
    std::this_thread::sleep_for(std::chrono::duration<double>(novelty_s));
  }
  CandidateBatch do_ask(uint64_t, const Archive&) override {
    nap();
    return CandidateBatch(1);
  }
  InsertStats do_tell(uint64_t, const CandidateBatch&, const Evaluations&, Archive&) override {
    nap();
    return {};
  }
};

TEST(Emitter, NoveltyTimeIsCountedOnceAndNotAsAskOrTell) {
  Archive archive(std::make_shared<GridLocator>(std::vector<uint32_t>{2}, Eigen::VectorXd::Zero(1),
                                                Eigen::VectorXd::Ones(1)),
                  1);
  SleepyEmitter e;
  e.novelty_s = 0.2;
  const CandidateBatch c = e.ask(0, archive);
  e.tell(0, c, Evaluations(), archive);
  EXPECT_GE(e.times().novelty_s, 0.4);
  // The hooks do nothing but nap: what is left for ask and tell is the call overhead.
  EXPECT_LT(e.times().ask_s, 0.15);
  EXPECT_LT(e.times().tell_s, 0.15);
  EXPECT_GE(e.times().ask_s, 0.0);
  EXPECT_GE(e.times().tell_s, 0.0);
}

}  // namespace
}  // namespace qdfleet
