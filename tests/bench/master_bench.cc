// Master-side throughput: everything the master does per generation except the
// evaluations themselves (selection, isoline variation, batch insertion), the CVT
// locator's costs, a CMA-ES generation (ask + tell) and a CMA-ME pool's.
#include <benchmark/benchmark.h>

#include <atomic>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include <memory>
#include <vector>

#include "common/rng.h"
#include "master/archive/archive.h"
#include "master/archive/cell_locator.h"
#include "common/tasks/function_tasks.h"
#include "master/emitters/cma_es.h"
#include "master/emitters/cma_me.h"
#include "master/emitters/isoline.h"
#include "master/emitters/novelty_archive.h"

namespace qdfleet {
namespace {

constexpr int kGenotypeDim = 100;
constexpr uint64_t kSeed = 2022;

// Stand-in scoring, cheap next to the master's work: descriptor = the first two genes,
// fitness = minus the genes' standard deviation (the arm task's fitness).
void score(const Eigen::MatrixXf& genotypes, EvaluatedBatch* batch) {
  const int n = static_cast<int>(genotypes.cols());
  batch->genotypes = genotypes;
  batch->descriptors = genotypes.topRows(2).cast<double>();
  const Eigen::RowVectorXf mean = genotypes.colwise().mean();
  const Eigen::RowVectorXf variance =
      (genotypes.rowwise() - mean).colwise().squaredNorm() / kGenotypeDim;
  batch->fitness = -variance.cast<double>().array().sqrt().transpose();
  batch->valid.assign(n, 1);
}

// One MAP-Elites generation on a 100x100 grid over [0, 1]^2 with 100-D genotypes, the
// archive prefilled from random genotypes. Items are candidates.
void BM_MasterStep(benchmark::State& state) {
  const int batch_size = static_cast<int>(state.range(0));
  auto grid = std::make_shared<GridLocator>(std::vector<uint32_t>{100, 100},
                                            Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1));
  Archive archive(grid, kGenotypeDim);
  const Eigen::VectorXf lower = Eigen::VectorXf::Zero(kGenotypeDim);
  const Eigen::VectorXf upper = Eigen::VectorXf::Ones(kGenotypeDim);

  Rng init(derive_key(kSeed, static_cast<uint64_t>(Stream::kInit)));
  EvaluatedBatch batch;
  for (int round = 0; round < 10; ++round) {
    Eigen::MatrixXf random(kGenotypeDim, 10000);
    for (Eigen::Index i = 0; i < random.size(); ++i) {
      random.data()[i] = static_cast<float>(init.uniform());
    }
    score(random, &batch);
    archive.add(batch);
  }
  state.counters["prefilled_cells"] = archive.filled();

  Rng rng(derive_key(kSeed, static_cast<uint64_t>(Stream::kVariation)));
  Eigen::MatrixXf parents1(kGenotypeDim, batch_size), parents2(kGenotypeDim, batch_size);
  for (auto _ : state) {
    const std::vector<int> cells = archive.sample_cells(2 * batch_size, rng);
    for (int j = 0; j < batch_size; ++j) {
      parents1.col(j) = archive.genotypes().col(cells[j]);
      parents2.col(j) = archive.genotypes().col(cells[batch_size + j]);
    }
    const Eigen::MatrixXf children =
        isoline_variation(parents1, parents2, 0.05f, 0.1f, lower, upper, rng);
    score(children, &batch);
    const InsertStats stats = archive.add(batch);
    benchmark::DoNotOptimize(stats);
  }
  state.SetItemsProcessed(state.iterations() * batch_size);
  state.counters["final_cells"] = archive.filled();
}
BENCHMARK(BM_MasterStep)->Arg(1024)->Arg(100)->Unit(benchmark::kMicrosecond);

// One nearest-centroid lookup among 1,024 CVT cells in 2-D.
void BM_CvtLocate(benchmark::State& state) {
  const CvtLocator cvt(1024, 10000, 20, Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1), kSeed);
  Rng rng(derive_key(kSeed, 1));
  std::vector<double> points(2 * 4096);
  for (double& v : points) v = rng.uniform();
  size_t next = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(cvt.locate(&points[2 * next]));
    next = (next + 1) & 4095;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_CvtLocate);

// Building a CVT: samples, cells, iteration cap.
void BM_CvtBuild(benchmark::State& state) {
  const int samples = static_cast<int>(state.range(0));
  const int cells = static_cast<int>(state.range(1));
  const int max_iterations = static_cast<int>(state.range(2));
  int iterations = 0;
  for (auto _ : state) {
    const CvtLocator cvt(cells, samples, max_iterations, Eigen::Vector2d(0, 0),
                         Eigen::Vector2d(1, 1), kSeed);
    iterations = cvt.iterations_run();
    benchmark::DoNotOptimize(cvt.centroids().data());
  }
  state.counters["lloyd_iterations"] = iterations;
}
BENCHMARK(BM_CvtBuild)->Args({10000, 1024, 100})->Unit(benchmark::kMillisecond);
// The papers' size, measured once.
BENCHMARK(BM_CvtBuild)->Args({50000, 1024, 100})->Iterations(1)->Unit(benchmark::kMillisecond);

// MEMES' novelty per generation: 16,384 sample descriptors scored (k = 10) against a full
// FIFO novelty archive of 50,000, after the generation's 32 offers replaced the oldest
// entries (so the k-d tree is rebuilt each time). Args: descriptor dimension.
void BM_NoveltyGeneration(benchmark::State& state) {
  const int dim = static_cast<int>(state.range(0));
  NoveltyArchive fifo(50000, dim);
  Rng rng(derive_key(kSeed, 2));
  std::vector<double> d(dim);
  for (int i = 0; i < 50000; ++i) {
    for (double& v : d) v = rng.uniform();
    fifo.add(d.data());
  }
  Eigen::MatrixXd queries(dim, 16384);
  for (Eigen::Index i = 0; i < queries.size(); ++i) queries.data()[i] = rng.uniform();
  for (auto _ : state) {
    for (int i = 0; i < 32; ++i) {
      for (double& v : d) v = rng.uniform();
      fifo.add(d.data());
    }
    benchmark::DoNotOptimize(fifo.novelty(queries, 10).data());
  }
  state.SetItemsProcessed(state.iterations() * queries.cols());
}
BENCHMARK(BM_NoveltyGeneration)->Arg(2)->Arg(4)->Unit(benchmark::kMillisecond);

// One CMA-ES generation, ask + tell, on the sphere (the ranking costs nothing next to it):
// dimension, separable (0/1). The default population (4 + 3 ln n: 17 at 100, 24 at 1000);
// the full variant's eigendecomposition every 1 / (10 n (c1 + cmu)) generations is in the
// average. Items are generations.
void BM_CmaGeneration(benchmark::State& state) {
  const int dim = static_cast<int>(state.range(0));
  CmaParameters p;
  p.separable = state.range(1) != 0;
  CmaEs es(Eigen::VectorXd::Constant(dim, 1.0), p, kSeed);
  Eigen::VectorXd values(es.population());
  for (auto _ : state) {
    const Eigen::MatrixXd& x = es.ask();
    for (int k = 0; k < x.cols(); ++k) values[k] = x.col(k).squaredNorm();
    es.tell_values(values);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_CmaGeneration)->Args({100, 0})->Args({1000, 0})->Args({100, 1})->Args({1000, 1})
    ->Unit(benchmark::kMicrosecond);

// One CMA-ME generation of the papers' pool (15 emitters x 36 candidates) on the sphere
// with linear-projection descriptors, 100 x 100 grid: ask, the archive's batch insertion and
// every emitter's ranking and update (the sphere is scored here, outside the timing).
// Arguments: dimension, separable (0/1). Items are generations. At 1000 genes the full
// covariances' eigendecompositions fall due every 5th generation: 20 generations hold four.
void BM_CmaMeGeneration(benchmark::State& state) {
  config::TaskConfig task;
  task.set_name("sphere");
  task.mutable_function()->set_dimensions(static_cast<uint32_t>(state.range(0)));
  const TaskSpec spec = function_task_spec(task);
  config::CmaMe settings;
  settings.set_separable(state.range(1) != 0);
  CmaMeEmitter emitter(settings, spec, kSeed);
  Archive archive(std::make_shared<GridLocator>(std::vector<uint32_t>{100, 100}, spec.descriptor_lower,
                                                spec.descriptor_upper),
                  spec.genotype_dim);
  const FunctionTaskInfo& sphere = *find_function_task("sphere");
  uint64_t generation = 0;
  for (auto _ : state) {
    const CandidateBatch batch = emitter.ask(generation, archive);
    state.PauseTiming();
    const Eigen::MatrixXf x = batch.genotypes();
    Evaluations e;
    e.fitness.resize(batch.size());
    e.descriptors.resize(2, batch.size());
    e.valid.assign(batch.size(), 1);
    for (int i = 0; i < batch.size(); ++i) e.fitness[i] = sphere.evaluate(x.col(i).data(), spec.genotype_dim, e.descriptors.col(i).data());
    state.ResumeTiming();
    emitter.tell(generation++, batch, e, archive);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_CmaMeGeneration)->Args({100, 0})->Args({100, 1})->Args({1000, 1})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_CmaMeGeneration)->Args({1000, 0})->Iterations(20)->Unit(benchmark::kMillisecond);

// How long a hand-off to a sleeping thread takes: a handler posted to an io_context whose
// thread is blocked waiting (the way results reach the master in qd-run), and a unit handed
// to a pool thread blocked on a condition variable (the way units reach the evaluation
// threads). Each is on the critical path of every synchronous generation.
void BM_WakeIoThread(benchmark::State& state) {
  boost::asio::io_context io;
  auto work = boost::asio::make_work_guard(io);
  std::thread runner([&] { io.run(); });
  for (auto _ : state) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));  // it is asleep again
    std::atomic<bool> ran{false};
    const auto t0 = std::chrono::steady_clock::now();
    boost::asio::post(io, [&] { ran = true; });
    while (!ran) {
    }
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  work.reset();
  runner.join();
}
BENCHMARK(BM_WakeIoThread)->UseManualTime()->Iterations(2000)->Unit(benchmark::kMicrosecond);

void BM_WakePoolThread(benchmark::State& state) {
  std::mutex mutex;
  std::condition_variable cv;
  bool queued = false, stop = false;
  std::atomic<bool> taken{false};
  std::thread pool([&] {
    for (;;) {
      std::unique_lock<std::mutex> lock(mutex);
      cv.wait(lock, [&] { return queued || stop; });
      if (stop) return;
      queued = false;
      taken = true;
    }
  });
  for (auto _ : state) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));
    taken = false;
    const auto t0 = std::chrono::steady_clock::now();
    {
      std::lock_guard<std::mutex> lock(mutex);
      queued = true;
    }
    cv.notify_one();
    while (!taken) {
    }
    state.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    stop = true;
  }
  cv.notify_one();
  pool.join();
}
BENCHMARK(BM_WakePoolThread)->UseManualTime()->Iterations(2000)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace qdfleet
