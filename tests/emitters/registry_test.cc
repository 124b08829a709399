// The emitter registry: one row per algorithm, found from the config by reflection. A toy
// algorithm defined here (its config message in toy_emitter.proto, its class below, one
// registry row) runs through the whole master and fleet, checkpoints and resumes, with no
// other file knowing of it. (Each built-in algorithm's resume check is in its own test:
// fixture::expect_resumes_exactly.)
// ctest: THREADS qdfleet_run qdfleet_worker qdfleet_test_proto
#include <gtest/gtest.h>

#include <set>

#include "common/config_error.h"
#include "common/rng.h"
#include "master/emitters/registry.h"
#include "tests/emitters/emitter_fixture.h"
#include "tests/emitters/toy_emitter.pb.h"
#include "tests/run/in_process_fleet.h"

namespace qdfleet {
namespace {

using namespace fixture;

// Uniform random genotypes, inserted as they come.
class ToyEmitter final : public Emitter {
 public:
  using Config = test::Toy;
  static constexpr bool kAsynchronous = true;
  static void validate(const Config& config, const std::string& where) {
    require(config.batch_size() >= 1, "config: " + where + ".batch_size must be >= 1");
  }
  static EmitterFootprint footprint(const Config& config, const TaskSpec& /*spec*/) {
    return {config.batch_size(), 0};
  }
  ToyEmitter(const Config& config, const TaskSpec& spec, uint64_t seed)
      : batch_size_(static_cast<int>(config.batch_size())), spec_(spec), seed_(seed) {}

  std::string save_state() const override { return std::to_string(told_); }
  void load_state(const std::string& state) override { told_ = std::stoull(state); }

 private:
  CandidateBatch do_ask(uint64_t generation, const Archive& /*archive*/) override {
    Rng rng(derive_key(seed_, 1234, generation));
    Eigen::MatrixXf x(spec_.genotype_dim, batch_size_);
    for (int j = 0; j < batch_size_; ++j)
      for (int k = 0; k < spec_.genotype_dim; ++k) x(k, j) = static_cast<float>(rng.uniform());
    return CandidateBatch::from_genotypes(x);
  }
  InsertStats do_tell(uint64_t /*generation*/, const CandidateBatch& candidates,
                      const Evaluations& evaluations, Archive& archive) override {
    told_ += static_cast<uint64_t>(evaluations.size());
    return archive.add(offers(candidates, evaluations));
  }

  int batch_size_;
  TaskSpec spec_;
  uint64_t seed_;
  uint64_t told_ = 0;
};

// The one registry row, added once per process.
void register_toy() {
  static const bool added = [] {
    EmitterRegistry::instance().add(
        emitter_row<ToyEmitter>(test::Toy::descriptor()->file()->FindExtensionByName("toy")));
    return true;
  }();
  (void)added;
}

const char* const kToy = "[qdfleet.test.toy] { batch_size: 20 }";

TEST(EmitterRegistry, AToyAlgorithmRunsThroughTheFleetWithOneRowAndItsOwnFiles) {
  register_toy();
  Experiment e = make(kToy, 10, 1000);
  ASSERT_NE(dynamic_cast<ToyEmitter*>(e.emitter.get()), nullptr);
  const InProcessRun run = run_in_process(e, 2);
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_EQ(run.summary.evaluations, 1000u);
  EXPECT_EQ(run.summary.generations, 50u);
  EXPECT_GT(run.summary.metrics.filled, 10);
  EXPECT_EQ(run.checkpoint.emitter_state(), "1000");
  // It resumes from its checkpoint like any algorithm, state included.
  checkpoint::Checkpoint cp = run.checkpoint;
  config::ExperimentConfig more;
  more.mutable_budget()->set_max_evaluations(1200);
  Experiment resumed = Experiment::resume(cp, more);
  EXPECT_EQ(resumed.emitter->save_state(), "1000");
  run_local(resumed, 10);
  EXPECT_EQ(resumed.emitter->save_state(), "1200");
}

TEST(EmitterRegistry, AToyAlgorithmDeclaredAsynchronousMayRunAsynchronously) {
  register_toy();
  auto cfg = parse_config_text(config_text(kToy, 10, 600), "test");
  cfg.mutable_scheduler()->set_mode(config::SchedulerConfig::ASYNCHRONOUS);
  Experiment e = Experiment::create(cfg);
  EXPECT_EQ(run_in_process(e, 2).summary.evaluations, 600u);
}

TEST(EmitterRegistry, TheToysSettingsAreCheckedWithTheirName) {
  register_toy();
  const std::string error = config_error_of("[qdfleet.test.toy] { batch_size: 0 }");
  EXPECT_NE(error.find("emitter.[qdfleet.test.toy].batch_size"), std::string::npos) << error;
}

TEST(EmitterRegistry, EveryOneofMemberHasExactlyOneRow) {
  const auto* kind = config::EmitterConfig::descriptor()->FindOneofByName("kind");
  ASSERT_NE(kind, nullptr);
  std::set<const google::protobuf::FieldDescriptor*> rows;
  for (const EmitterRow& row : EmitterRegistry::instance().rows()) {
    EXPECT_TRUE(rows.insert(row.field).second) << row.field->full_name();
    EXPECT_TRUE(row.field->containing_oneof() == kind || row.field->is_extension())
        << row.field->full_name();
  }
  for (int i = 0; i < kind->field_count(); ++i)
    EXPECT_EQ(rows.count(kind->field(i)), 1u) << kind->field(i)->name() << " has no registry row";
  EXPECT_THROW(EmitterRegistry::instance().add(emitter_row<ToyEmitter>(kind->field(0))),
               std::invalid_argument);  // a second row for map_elites
}

TEST(EmitterRegistry, AConfigNamesExactlyOneAlgorithm) {
  register_toy();
  EXPECT_NE(config_error_of("").find("names no algorithm"), std::string::npos);
  EXPECT_NE(config_error_of(std::string(kMapElites) + " " + kToy).find("more than one algorithm"),
            std::string::npos);
}

}  // namespace
}  // namespace qdfleet
