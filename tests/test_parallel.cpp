// parallel_phases: every element of every phase runs once, after the whole phase before it, on any
// number of threads, and never waits on a thread that does not come.
#include <drape/parallel.hpp>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <vector>

namespace drape {
namespace {

/// Phase k sets value[k + 1][i] from value[k] at i and half the array away, which another thread's
/// piece wrote: correct only if phase k ran whole before phase k + 1 began. The first half takes
/// longer, so a thread that did not wait would run ahead. Sizes differ by phase, some below the
/// grain, one empty.
struct Chain {
  static constexpr std::size_t kPhases = 12, kSize = 5000;
  std::vector<std::vector<std::uint64_t>> value;
  std::vector<std::vector<int>> runs;  ///< times each element of each phase ran
  std::vector<std::atomic<std::size_t>> finished = std::vector<std::atomic<std::size_t>>(kPhases);
  std::atomic<int> early{0};  ///< pieces that began before the phase before them had finished
  Chain() : value(kPhases + 1, std::vector<std::uint64_t>(kSize)), runs(kPhases, std::vector<int>(kSize)) {
    for (std::size_t i = 0; i < kSize; ++i) value[0][i] = i;
  }
  std::uint64_t next(std::size_t k, std::size_t i) const {
    return 3 * value[k][i] + value[k][(i + kSize / 2) % kSize];
  }
  static void slow_down(std::size_t i) {
    volatile std::uint64_t sink = i;
    for (int j = 0; j < 50; ++j) sink = sink * 7 + 1;
  }
  static std::size_t size_of(std::size_t k) { return k == 3 ? 0 : k % 4 == 1 ? 100 : kSize - 37 * k; }
  void run(std::span<PhaseCounters> counters) {
    parallel_phases(counters, 256, [](std::size_t k) { return ChunkRange(0, size_of(k), 256); },
                    [&](std::size_t k, const ChunkRange& range) {
                      if (k > 0 && finished[k - 1].load() != size_of(k - 1)) ++early;
                      for (std::size_t i = range.begin(); i != range.end(); ++i) {
                        value[k + 1][i] = next(k, i);
                        ++runs[k][i];
                        if (i < kSize / 2) slow_down(i);
                      }
                      finished[k] += range.size();
                    });
  }
  /// The same phases one after another on this thread.
  static std::vector<std::uint64_t> expected_last() {
    Chain serial;
    for (std::size_t k = 0; k < kPhases; ++k)
      for (std::size_t i = 0; i < size_of(k); ++i)
        serial.value[k + 1][i] = serial.next(k, i);
    return serial.value.back();
  }
  void expect_each_element_ran_once() const {
    ASSERT_EQ(early.load(), 0) << "pieces began before the phase before them had finished";
    for (std::size_t k = 0; k < kPhases; ++k)
      for (std::size_t i = 0; i < kSize; ++i)
        ASSERT_EQ(runs[k][i], i < size_of(k) ? 1 : 0) << "phase " << k << ", element " << i;
  }
};

TEST(ParallelPhases, EachPhaseRunsWholeAfterTheOneBeforeOnAnyThreadCount) {
  const std::vector<std::uint64_t> expected = Chain::expected_last();
  for (std::size_t threads : {1, 2, 4}) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    for (int repeat = 0; repeat < 20; ++repeat) {
      Chain chain;
      std::vector<PhaseCounters> counters(Chain::kPhases);
      chain.run(counters);
      chain.expect_each_element_ran_once();
      ASSERT_EQ(chain.value.back(), expected) << threads << " threads, repeat " << repeat;
    }
  }
}

// Two outer tasks, one per thread, each running its own phases: neither thread is free to pick up
// the other's pieces while it waits in its own, so each must run all of its pieces alone.
TEST(ParallelPhases, AThreadThatNeverComesIsNotWaitedFor) {
  const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
  const std::vector<std::uint64_t> expected = Chain::expected_last();
  std::vector<Chain> chains(2);
  std::vector<std::vector<PhaseCounters>> counters(2);
  for (auto& c : counters) c = std::vector<PhaseCounters>(Chain::kPhases);
  tbb::parallel_for(0, 2, 1, [&](int j) { chains[j].run(counters[j]); }, tbb::simple_partitioner());
  for (const Chain& chain : chains) {
    chain.expect_each_element_ran_once();
    EXPECT_EQ(chain.value.back(), expected);
  }
}

}  // namespace
}  // namespace drape
