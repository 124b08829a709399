// Linked into the unit-test binaries not labelled THREADS (tests/CMakeLists.txt), in builds
// without a sanitizer: a test of such a binary that starts a thread fails. The
// ThreadSanitizer pass of deploy/test.sh runs only the labelled binaries (a race needs two
// threads), so a test that starts threads unlabelled would silently escape it.
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <pthread.h>

#include <atomic>

namespace {

std::atomic<int> threads_started{0};

class NoThreadsStarted : public ::testing::Environment {
 public:
  void TearDown() override {
    if (threads_started.load() > 0) {
      ADD_FAILURE() << threads_started.load()
                    << " thread(s) started by a test binary not labelled THREADS in tests/CMakeLists.txt: "
                       "label it, or the ThreadSanitizer pass (label unit_threads) never runs it";
    }
  }
};

const auto* const registered = ::testing::AddGlobalTestEnvironment(new NoThreadsStarted);

}  // namespace

// Interposes the C library's pthread_create (std::thread, Boost.Asio and GLib all end there)
// and counts the threads before starting them.
extern "C" int pthread_create(pthread_t* thread, const pthread_attr_t* attr, void* (*start)(void*),
                              void* arg) noexcept {
  using Create = int (*)(pthread_t*, const pthread_attr_t*, void* (*)(void*), void*);
  static const auto real = reinterpret_cast<Create>(dlsym(RTLD_NEXT, "pthread_create"));
  threads_started.fetch_add(1);
  return real(thread, attr, start, arg);
}
