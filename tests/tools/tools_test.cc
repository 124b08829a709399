// Operator tools without processes: nested and 2-D archive plots, metric curves, the wire
// catalog's tolerant decoding, and the frames qd-top renders from STATUS and HEARTBEAT
// messages.
#include <cairo.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "common/config_error.h"
#include "common/progress.h"
#include "common/wire/message_auth.h"
#include "common/wire/transport.h"
#include "master/archive/cell_locator.h"
#include "master/plot/archive_plot.h"
#include "master/plot/curves_plot.h"
#include "master/tools/fleet_view.h"
#include "master/tools/wire_catalog.h"

namespace qdfleet {
namespace {

class TempDir {
 public:
  TempDir() {
    char tmpl[] = "/tmp/qdfleet-tools-XXXXXX";
    path_ = ::mkdtemp(tmpl);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

struct Png {
  int width = 0, height = 0;
  std::vector<uint32_t> px;
  uint32_t at(int x, int y) const { return px[static_cast<size_t>(y) * width + x]; }
  size_t colours() const { return std::set<uint32_t>(px.begin(), px.end()).size(); }
};

Png read_png(const std::string& path) {
  cairo_surface_t* s = cairo_image_surface_create_from_png(path.c_str());
  Png p;
  if (cairo_surface_status(s) == CAIRO_STATUS_SUCCESS) {
    p.width = cairo_image_surface_get_width(s);
    p.height = cairo_image_surface_get_height(s);
    const int stride = cairo_image_surface_get_stride(s);
    const unsigned char* d = cairo_image_surface_get_data(s);
    for (int y = 0; y < p.height; ++y)
      for (int x = 0; x < p.width; ++x) p.px.push_back(reinterpret_cast<const uint32_t*>(d + y * stride)[x] & 0xFFFFFF);
  }
  cairo_surface_destroy(s);
  return p;
}

TaskSpec box_spec(int d) {
  TaskSpec spec;
  spec.name = "box";
  spec.genotype_dim = 2;
  spec.descriptor_dim = d;
  spec.descriptor_lower = Eigen::VectorXd::Zero(d);
  spec.descriptor_upper = Eigen::VectorXd::Ones(d);
  spec.qd_offset = 1;
  return spec;
}

// Puts one elite at descriptor `d` with fitness `f`.
void put(Archive& a, const std::vector<double>& d, double f) {
  EvaluatedBatch b;
  b.genotypes = Eigen::MatrixXf::Zero(a.genotype_dim(), 1);
  b.fitness = Eigen::VectorXd::Constant(1, f);
  b.descriptors = Eigen::Map<const Eigen::MatrixXd>(d.data(), static_cast<int>(d.size()), 1);
  b.valid = {1};
  a.add(b);
}

// Colours within 2 levels per channel (cairo rounds, the pixel path truncates).
bool near(uint32_t a, uint32_t b) {
  for (int shift : {0, 8, 16}) {
    const int ca = (a >> shift) & 0xFF, cb = (b >> shift) & 0xFF;
    if (std::abs(ca - cb) > 2) return false;
  }
  return true;
}

constexpr uint32_t kGrey = 0xE5E5E5;   // empty cells (0.90 grey)
constexpr uint32_t kLow = 0x440153;    // viridis(0): the lowest fitness
constexpr uint32_t kHigh = 0xFDE724;   // viridis(1): the highest fitness
// Plot area of archive_plot.cc: 560 px square at (80, 56).
constexpr int kL = 80, kT = 56, kP = 560;

TEST(NestedPlot, FourDimensionalGridPutsCellsInTheirBlocks) {
  const TempDir dir;
  Archive a(std::make_shared<GridLocator>(std::vector<uint32_t>{6, 6, 5, 5}, Eigen::VectorXd::Zero(4),
                                          Eigen::VectorXd::Ones(4)),
            2);
  put(a, {0.01, 0.01, 0.01, 0.01}, -1.0);  // first cell: lower-left square of the lower-left block
  put(a, {0.99, 0.99, 0.99, 0.99}, 0.0);   // last cell: upper-right square of the upper-right block
  plot_archive(a, box_spec(4), "nested", dir.file("n.png"));
  const Png p = read_png(dir.file("n.png"));
  ASSERT_EQ(p.width, 770);
  ASSERT_EQ(p.height, 56 + 560 + 70 + 32);
  EXPECT_PRED2(near, p.at(kL + 2, kT + kP - 3), kLow);
  EXPECT_PRED2(near, p.at(kL + kP - 3, kT + 2), kHigh);
  EXPECT_PRED2(near, p.at(kL + kP / 2 + 5, kT + kP / 2 + 5), kGrey);  // an empty square in between
  EXPECT_GT(p.colours(), 10u);                                // text, colour bar, frame
}

TEST(NestedPlot, OddAndCvtDimensionsDraw) {
  const TempDir dir;
  Archive one(std::make_shared<GridLocator>(std::vector<uint32_t>{10}, Eigen::VectorXd::Zero(1),
                                            Eigen::VectorXd::Ones(1)),
              2);
  put(one, {0.05}, 1.0);
  plot_archive(one, box_spec(1), "1-D", dir.file("one.png"));
  const Png p1 = read_png(dir.file("one.png"));
  ASSERT_EQ(p1.width, 770);
  EXPECT_PRED2(near, p1.at(kL + 5, kT + kP / 2), kLow);      // only elite, full height of the strip
  EXPECT_PRED2(near, p1.at(kL + kP - 5, kT + kP / 2), kGrey);

  Archive three(std::make_shared<CvtLocator>(64, 2000, 20, Eigen::VectorXd::Zero(3), Eigen::VectorXd::Ones(3), 7),
                2);
  for (int i = 0; i < 50; ++i) put(three, {0.02 * i, 0.5, 1.0 - 0.02 * i}, -0.01 * i);
  plot_archive(three, box_spec(3), "3-D CVT", dir.file("three.png"));
  const Png p3 = read_png(dir.file("three.png"));
  EXPECT_EQ(p3.width, 770);
  EXPECT_GT(p3.colours(), 20u);
}

TEST(NestedPlot, TwoDimensionalGridKeepsItsSquares) {
  const TempDir dir;
  Archive a(std::make_shared<GridLocator>(std::vector<uint32_t>{4, 4}, Eigen::VectorXd::Zero(2),
                                          Eigen::VectorXd::Ones(2)),
            2);
  put(a, {0.1, 0.1}, -2.0);
  put(a, {0.9, 0.9}, 3.0);
  plot_archive(a, box_spec(2), "2-D", dir.file("g.png"));
  const Png p = read_png(dir.file("g.png"));
  ASSERT_EQ(p.width, 770);
  ASSERT_EQ(p.height, 686);
  EXPECT_PRED2(near, p.at(kL + 20, kT + kP - 20), kLow);
  EXPECT_PRED2(near, p.at(kL + kP - 20, kT + 20), kHigh);
  EXPECT_PRED2(near, p.at(kL + 20, kT + 20), kGrey);
}

TEST(NestedPlot, TooManyDimensionsIsBadInput) {
  Archive a(std::make_shared<GridLocator>(std::vector<uint32_t>(7, 2), Eigen::VectorXd::Zero(7),
                                          Eigen::VectorXd::Ones(7)),
            2);
  EXPECT_THROW(plot_archive(a, box_spec(7), "x", "/tmp/never.png"), ConfigError);
}

TEST(Curves, DrawsPanelsFromMetricsCsv) {
  const TempDir dir;
  {
    std::ofstream out(dir.file("metrics.csv"));
    out << "generation,evaluations,wall_s,loop_s,eval_per_s,coverage,qd_score,max_fitness\n";
    for (int g = 1; g <= 20; ++g)
      out << g << "," << 100 * g << "," << 0.1 * g << "," << 0.05 * g << ",2000," << 2.0 * g << "," << 10.0 * g
          << "," << -1.0 / g << "\n";
  }
  const MetricsTable t = read_metrics_csv(dir.file("metrics.csv"));
  ASSERT_EQ(t.rows(), 20u);
  EXPECT_EQ(t.evaluations.back(), 2000);
  EXPECT_DOUBLE_EQ(t.loop_s.back(), 1.0);
  plot_curves(dir.file("metrics.csv"), dir.file("curves.png"));
  const Png p = read_png(dir.file("curves.png"));
  EXPECT_EQ(p.width, 860);
  EXPECT_EQ(p.height, 46 + 3 * 220);
  EXPECT_GT(p.colours(), 10u);
}

TEST(Curves, EmptyArchiveRowsAndSingleRowsStillDraw) {
  const TempDir dir;
  {
    std::ofstream out(dir.file("m.csv"));
    out << "generation,evaluations,wall_s,loop_s,eval_per_s,coverage,qd_score,max_fitness\n"
        << "1,100,0.1,0.1,1000,0,0,-inf\n";
  }
  EXPECT_NO_THROW(plot_curves(dir.file("m.csv"), dir.file("c.png")));
  EXPECT_EQ(read_png(dir.file("c.png")).width, 860);
}

TEST(Curves, BadFilesAreBadInput) {
  const TempDir dir;
  EXPECT_THROW(read_metrics_csv(dir.file("missing.csv")), ConfigError);
  {
    std::ofstream out(dir.file("cols.csv"));
    out << "generation,evaluations\n1,2\n";
  }
  EXPECT_THROW(read_metrics_csv(dir.file("cols.csv")), ConfigError);
  {
    std::ofstream out(dir.file("junk.csv"));
    out << "generation,evaluations,loop_s,coverage,qd_score,max_fitness\n1,2,x,4,5,6\n";
  }
  EXPECT_THROW(read_metrics_csv(dir.file("junk.csv")), ConfigError);
  {
    std::ofstream out(dir.file("header.csv"));
    out << "generation,evaluations,loop_s,coverage,qd_score,max_fitness\n";
  }
  EXPECT_THROW(plot_curves(dir.file("header.csv"), dir.file("x.png")), ConfigError);
}

// --- wire catalog and fleet view -------------------------------------------------------------

qdwire::master_status_t status(int64_t evaluations) {
  qdwire::master_status_t s;
  s.utime = 1;
  s.run_id = 0xabc;
  s.epoch = 0;
  s.experiment = "demo";
  s.generation = 12;
  s.evaluations = evaluations;
  s.max_evaluations = 10000;
  s.eval_per_s = 1000;
  s.work_bytes_per_eval = 31;
  s.result_bytes_per_eval = 25;
  s.coverage = 42.5;
  s.qd_score = 123.25;
  s.max_fitness = -0.0625;
  s.workers_alive = 2;
  s.units_in_flight = 3;
  s.units_queued = 1;
  s.units_reissued = 4;
  s.results_duplicate = 5;
  s.units_quarantined = 6;
  s.reject_reasons = {"malformed result", "result from another run or epoch"};
  s.reject_counts = {2, 7};
  s.n_reject_reasons = 2;
  s.messages_rejected = 9;
  s.done = false;
  s.state = qdwire::master_status_t::STATE_RUNNING;
  s.n_warnings = 0;
  return s;
}

qdwire::worker_heartbeat_t heartbeat(const std::string& id, int64_t utime, int64_t evals, double busy) {
  qdwire::worker_heartbeat_t hb{};
  hb.utime = utime;
  hb.worker_id = id;
  hb.host = "host-" + id;
  hb.pid = 1234;
  hb.threads = 2;
  hb.run_id = 0xabc;
  hb.epoch = 0;
  hb.replies_sent = 0;
  hb.free_slots = 1;
  hb.last_seq_received = 5;
  hb.units_received = 10;
  hb.units_done = 7;
  hb.evaluations_done = evals;
  hb.units_rejected = 0;
  hb.busy_seconds = busy;
  hb.n_warnings = 0;
  return hb;
}

TEST(WireCatalog, IdentifiesTypesAndAcceptsAnHmacTag) {
  std::vector<uint8_t> m = encode_message(status(10));
  WireType t;
  EXPECT_EQ(decode_any(m.data(), m.size(), &t), Decoded::kExact);
  EXPECT_EQ(t, WireType::kMasterStatus);
  EXPECT_STREQ(wire_type_name(t), "master_status_t");

  const MessageAuth auth("0123456789abcdef-key");
  const size_t n = m.size();
  m.resize(n + MessageAuth::kTagSize);
  auth.sign("QD/STATUS", m.data(), n, m.data() + n);
  EXPECT_EQ(decode_any(m.data(), m.size()), Decoded::kTagged);

  m.resize(n + 5);  // neither exact nor a tag
  EXPECT_EQ(decode_any(m.data(), m.size()), Decoded::kNo);
  m.resize(n - 3);  // truncated
  EXPECT_EQ(decode_any(m.data(), m.size()), Decoded::kNo);
  const uint8_t junk[4] = {1, 2, 3, 4};
  EXPECT_EQ(identify_wire_type(junk, 4), WireType::kUnknown);

  const std::vector<uint8_t> hb = encode_message(heartbeat("w1", 1, 2, 3));
  EXPECT_EQ(identify_wire_type(hb.data(), hb.size()), WireType::kWorkerHeartbeat);
}

TEST(FleetView, RendersMasterProgressWorkersAndRejects) {
  FleetView view("QD");
  const int64_t t0 = 1000000000;
  std::vector<uint8_t> s = encode_message(status(2500));
  EXPECT_TRUE(view.on_message("QD/STATUS", s.data(), s.size(), t0));
  std::vector<uint8_t> a1 = encode_message(heartbeat("w1", 100000000, 1000, 1.0));
  std::vector<uint8_t> a2 = encode_message(heartbeat("w1", 101000000, 3000, 2.8));  // 2000 eval/s, 90 % busy
  std::vector<uint8_t> b1 = encode_message(heartbeat("w2", 100000000, 500, 0.0));
  EXPECT_TRUE(view.on_message("QD/HEARTBEAT", a1.data(), a1.size(), t0));
  EXPECT_TRUE(view.on_message("QD/HEARTBEAT", b1.data(), b1.size(), t0));
  EXPECT_TRUE(view.on_message("QD/HEARTBEAT", a2.data(), a2.size(), t0 + 1000000));

  const std::string frame = view.render(t0 + 1500000);
  EXPECT_NE(frame.find("experiment demo"), std::string::npos) << frame;
  EXPECT_NE(frame.find("[running]"), std::string::npos) << frame;
  EXPECT_NE(frame.find("generation 12"), std::string::npos) << frame;
  EXPECT_NE(frame.find("evaluations 2,500 / 10,000"), std::string::npos) << frame;
  EXPECT_NE(frame.find("25.0%"), std::string::npos) << frame;
  EXPECT_NE(frame.find("eval/s 1,000"), std::string::npos) << frame;
  EXPECT_NE(frame.find("ETA 8s"), std::string::npos) << frame;  // 7500 left at 1000 eval/s
  EXPECT_NE(frame.find("coverage 42.50%"), std::string::npos) << frame;
  EXPECT_NE(frame.find("QD score 123.25"), std::string::npos) << frame;
  EXPECT_NE(frame.find("wire bytes per evaluation: 31 to workers, 25 back"), std::string::npos) << frame;
  EXPECT_NE(frame.find("rejected messages: 9"), std::string::npos) << frame;
  // Reasons sorted by count.
  const size_t r7 = frame.find("7  result from another run or epoch");
  const size_t r2 = frame.find("2  malformed result");
  ASSERT_NE(r7, std::string::npos) << frame;
  ASSERT_NE(r2, std::string::npos) << frame;
  EXPECT_LT(r7, r2);
  // Worker rows: host, pid, threads, eval/s, in-flight, busy share, heartbeat age.
  const size_t w1 = frame.find("  w1 ");
  ASSERT_NE(w1, std::string::npos) << frame;
  const std::string row = frame.substr(w1, frame.find('\n', w1) - w1);
  EXPECT_NE(row.find("host-w1"), std::string::npos) << row;
  EXPECT_NE(row.find("1234"), std::string::npos) << row;
  EXPECT_NE(row.find("2,000"), std::string::npos) << row;
  EXPECT_NE(row.find(" 3 "), std::string::npos) << row;  // 10 received - 7 done
  EXPECT_NE(row.find("90%"), std::string::npos) << row;
  EXPECT_NE(row.find("0.5s ago"), std::string::npos) << row;
  EXPECT_NE(frame.find("workers: 2 heard from"), std::string::npos) << frame;
  EXPECT_NE(frame.find("bus: 4 messages"), std::string::npos) << frame;
  EXPECT_NE(frame.find("0 undecoded"), std::string::npos) << frame;
}

TEST(FleetView, MarksSilentWorkersLostAndStaleStatus) {
  FleetView view("QD");
  view.on_status(status(100), 0);
  view.on_heartbeat(heartbeat("quiet", 1, 10, 0), 0);
  const std::string frame = view.render(10 * 1000000);  // 10 s later
  EXPECT_NE(frame.find("stale, last status 10.0s ago"), std::string::npos) << frame;
  EXPECT_NE(frame.find("LOST, 10.0s ago"), std::string::npos) << frame;
  EXPECT_NE(frame.find("1 lost"), std::string::npos) << frame;
  EXPECT_EQ(view.render(120 * 1000000).find("quiet"), std::string::npos);  // forgotten
}

TEST(FleetView, DoneRunAndTaggedAndBrokenMessages) {
  FleetView view("EXP");
  qdwire::master_status_t s = status(10000);
  s.done = true;
  s.state = qdwire::master_status_t::STATE_COMPLETED;
  std::vector<uint8_t> m = encode_message(s);
  const MessageAuth auth("0123456789abcdef-key");
  const size_t n = m.size();
  m.resize(n + MessageAuth::kTagSize);
  auth.sign("EXP/STATUS", m.data(), n, m.data() + n);
  EXPECT_TRUE(view.on_message("EXP/STATUS", m.data(), m.size(), 5));
  EXPECT_TRUE(view.run_done());
  const uint8_t junk[12] = {0};
  EXPECT_FALSE(view.on_message("EXP/HEARTBEAT", junk, sizeof junk, 6));
  EXPECT_TRUE(view.on_message("OTHER/X", junk, sizeof junk, 7));  // not the fleet's: only counted
  const std::string frame = view.render(8);
  EXPECT_NE(frame.find("[completed]"), std::string::npos) << frame;
  EXPECT_NE(frame.find("ETA 0s"), std::string::npos) << frame;
  EXPECT_NE(frame.find("1 undecoded"), std::string::npos) << frame;
  EXPECT_NE(frame.find("1 with HMAC tag"), std::string::npos) << frame;
  EXPECT_NE(frame.find("(no heartbeats yet)"), std::string::npos) << frame;
}

TEST(FleetView, NoStatusYet) {
  const FleetView view;
  EXPECT_NE(view.render(0).find("no master STATUS yet"), std::string::npos);
}

TEST(Format, ThousandsAndDurations) {
  EXPECT_EQ(group_thousands(0), "0");
  EXPECT_EQ(group_thousands(999), "999");
  EXPECT_EQ(group_thousands(1000), "1,000");
  EXPECT_EQ(group_thousands(-1234567), "-1,234,567");
  EXPECT_EQ(format_duration(42), "42s");
  EXPECT_EQ(format_duration(187), "3m07s");
  EXPECT_EQ(format_duration(7500), "2h05m");
  EXPECT_EQ(format_duration(-1), "?");
}

}  // namespace
}  // namespace qdfleet
