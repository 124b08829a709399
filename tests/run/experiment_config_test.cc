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
