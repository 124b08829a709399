#include <gtest/gtest.h>

#include <filesystem>

#include "common/config_error.h"
#include "master/run/experiment.h"
#include "master/run/experiment_config.h"

namespace qdfleet {
namespace {

const char* kMinimal = R"(
task { name: "arm" arm { dof: 4 } }
archive { grid { shape: [4, 4] } }
emitter { map_elites { batch_size: 8 } }
budget { max_evaluations: 64 }
)";

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, SyntaxErrorNamesOriginLineAndColumn) {
  const std::string err = error_of([] { parse_config_text("seed: 1\ntask { nmae: \"arm\" }\n", "x.pbtxt"); });
  EXPECT_NE(err.find("x.pbtxt:2:"), std::string::npos) << err;
  EXPECT_NE(err.find("nmae"), std::string::npos) << err;
}

TEST(Config, MissingFileIsAConfigError) {
  const std::string err = error_of([] { load_config("/nonexistent/cfg.pbtxt"); });
  EXPECT_NE(err.find("/nonexistent/cfg.pbtxt"), std::string::npos) << err;
}

TEST(Config, OverlayReplacesRepeatedFieldsAndMergesMessages) {
  auto cfg = parse_config_text(kMinimal, "base");
  overlay_config(parse_config_text("archive { grid { shape: [10, 20] } } budget { max_generations: 3 }", "set"), cfg);
  ASSERT_EQ(cfg.archive().grid().shape_size(), 2);
  EXPECT_EQ(cfg.archive().grid().shape(0), 10u);
  EXPECT_EQ(cfg.archive().grid().shape(1), 20u);
  EXPECT_EQ(cfg.budget().max_evaluations(), 64u);  // kept
  EXPECT_EQ(cfg.budget().max_generations(), 3u);
  EXPECT_EQ(cfg.task().arm().dof(), 4u);
}

TEST(Config, OverlayOfOneofMemberClearsTheOther) {
  auto cfg = parse_config_text(kMinimal, "base");
  overlay_config(parse_config_text("archive { cvt { cells: 16 samples: 100 } }", "set"), cfg);
  EXPECT_TRUE(cfg.archive().has_cvt());
  EXPECT_FALSE(cfg.archive().has_grid());
}

TEST(Config, ValidationNamesTheField) {
  auto cfg = parse_config_text(kMinimal, "base");
  EXPECT_NO_THROW(validate_config(cfg));
  cfg.mutable_budget()->Clear();
  EXPECT_NE(error_of([&] { validate_config(cfg); }).find("budget"), std::string::npos);
  cfg = parse_config_text(kMinimal, "base");
  cfg.mutable_archive()->mutable_grid()->set_shape(0, 0);
  EXPECT_NE(error_of([&] { validate_config(cfg); }).find("archive.grid.shape"), std::string::npos);
  cfg = parse_config_text(kMinimal, "base");
  cfg.mutable_emitter()->Clear();
  EXPECT_NE(error_of([&] { validate_config(cfg); }).find("emitter"), std::string::npos);
}

// Every rule of validate_config, one bad fragment each, and the field its message names.
TEST(Config, EveryValidationRuleRefusesItsBadValueByName) {
  struct Case {
    const char* fragment;
    const char* names;
  };
  const Case cases[] = {
      {"archive { grid { shape: [] } }", "archive.grid.shape is empty"},
      {"archive { grid { shape: [4, 0] } }", "archive.grid.shape entries"},
      {"archive { cvt { cells: 0 samples: 10 } }", "archive.cvt.cells"},
      {"archive { cvt { cells: 10 samples: 3000000000 } }", "archive.cvt.samples must be <="},
      {"archive { cvt { cells: 100 samples: 10 } }", "archive.cvt.samples (10) must be >="},
      {"archive { cvt { cells: 10 samples: 100 max_iterations: 0 } }", "archive.cvt.max_iterations"},
      {"budget { max_evaluations: 0 max_generations: 0 }", "budget.max_generations or budget.max_environment_steps"},
      {"scheduler { max_unit_bytes: 1000 }", "scheduler.max_unit_bytes"},
      {"scheduler { lease_floor_s: 0 }", "scheduler.lease_floor_s"},
      {"scheduler { lease_floor_s: inf }", "scheduler.lease_floor_s"},
      {"scheduler { lease_factor: 0.5 }", "scheduler.lease_factor"},
      {"scheduler { worker_timeout_s: -1 }", "scheduler.worker_timeout_s"},
      {"scheduler { max_attempts: 0 }", "scheduler.max_attempts"},
      {"scheduler { backup_floor_s: 0 }", "scheduler.backup_floor_s"},
      {"scheduler { backup_factor: 0.5 }", "scheduler.backup_factor"},
      {"output { progress_period_s: 0 }", "output.progress_period_s"},
      {"output { status_period_s: 0 }", "output.status_period_s"},
      {"channel_prefix: \"\"", "channel_prefix"},
      {"channel_prefix: \"QD.*\"", "channel_prefix"},
      {"channel_prefix: \"my run\"", "channel_prefix"},
      {"scheduler { mode: ASYNCHRONOUS } emitter { memes { } }", "ASYNCHRONOUS"},
      {"scheduler { policy_gradients_on_workers: true }", "scheduler.policy_gradients_on_workers"},
      {"scheduler { agents_on_workers: true }", "scheduler.agents_on_workers"},
  };
  for (const Case& c : cases) {
    auto cfg = parse_config_text(kMinimal, "base");
    config::ExperimentConfig overlay = parse_config_text(c.fragment, "set");
    // Repeated fields and oneofs as --set replaces them: an emptied shape stays empty.
    if (overlay.archive().has_grid() && overlay.archive().grid().shape_size() == 0)
      cfg.mutable_archive()->mutable_grid()->clear_shape();
    overlay_config(overlay, cfg);
    if (std::string(c.fragment).rfind("budget", 0) == 0) cfg.mutable_budget()->Clear();
    const std::string err = error_of([&] { validate_config(cfg); });
    EXPECT_NE(err.find(c.names), std::string::npos) << c.fragment << " -> '" << err << "'";
  }
  auto cfg = parse_config_text(kMinimal, "base");
  cfg.clear_task();
  EXPECT_NE(error_of([&] { validate_config(cfg); }).find("'task' is missing"), std::string::npos);
  cfg = parse_config_text(kMinimal, "base");
  cfg.clear_archive();
  EXPECT_NE(error_of([&] { validate_config(cfg); }).find("'archive' needs"), std::string::npos);
}

TEST(Config, ImpossibleArchiveShapeIsRejected) {
  auto cfg = parse_config_text(kMinimal, "base");
  overlay_config(parse_config_text("archive { grid { shape: [4, 4, 4] } }", "set"), cfg);
  const std::string err = error_of([&] { Experiment::create(cfg); });
  EXPECT_NE(err.find("descriptor dimensions"), std::string::npos) << err;
  cfg = parse_config_text(kMinimal, "base");
  overlay_config(parse_config_text("archive { cvt { cells: 100 samples: 10 } }", "set"), cfg);
  EXPECT_NE(error_of([&] { Experiment::create(cfg); }).find("samples"), std::string::npos);
}

TEST(Config, UnknownTaskIsRejected) {
  auto cfg = parse_config_text(kMinimal, "base");
  cfg.mutable_task()->set_name("walker9d");
  EXPECT_NE(error_of([&] { Experiment::create(cfg); }).find("unknown task 'walker9d'"),
            std::string::npos);
}

TEST(Config, ShippedExampleConfigsAreValid) {
  int checked = 0;
  for (const auto& entry :
       std::filesystem::recursive_directory_iterator(std::string(QD_SOURCE_DIR) + "/deploy/configs")) {
    if (entry.path().extension() != ".pbtxt") continue;
    const config::ExperimentConfig cfg = load_config(entry.path().string());
    if (cfg.archive().has_cvt()) {  // skip the k-means: the shape and the rest are checked
      EXPECT_NO_THROW(validate_config(cfg)) << entry.path();
      EXPECT_NO_THROW(make_task_spec(cfg.task())) << entry.path();
    } else {
      EXPECT_NO_THROW(Experiment::create(cfg)) << entry.path();
    }
    ++checked;
  }
  EXPECT_GE(checked, 20);
  // The CVT example builds 1,024 centroids from 50,000 points; validate it without that.
  auto cvt = load_config(std::string(QD_SOURCE_DIR) + "/deploy/configs/arm_cvt.pbtxt");
  EXPECT_NO_THROW(validate_config(cvt));
  EXPECT_EQ(cvt.archive().cvt().cells(), 1024u);
}

}  // namespace
}  // namespace qdfleet
