// parallel_phases: every element of every phase runs once, after the whole phase before it, on any
// number of threads, and never waits on a thread that does not come.
#include <drape/parallel.hpp>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <gtest/gtest.h>

#include <array>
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
  void run(std::span<PhaseCounters> counters, PhaseShares& shares) {
    parallel_phases(counters, shares, 256, [](std::size_t k) { return ChunkRange(0, size_of(k), 256); },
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
    PhaseShares shares;  // kept over the repeats: the slow first half moves the pieces' ends
    for (int repeat = 0; repeat < 20; ++repeat) {
      Chain chain;
      std::vector<PhaseCounters> counters(Chain::kPhases);
      chain.run(counters, shares);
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
  std::vector<PhaseShares> shares(2);
  tbb::parallel_for(0, 2, 1, [&](int j) { chains[j].run(counters[j], shares[j]); }, tbb::simple_partitioner());
  for (const Chain& chain : chains) {
    chain.expect_each_element_ran_once();
    EXPECT_EQ(chain.value.back(), expected);
  }
}

// The shares follow the threads' speeds, within bounds, and cut every range into pieces that
// cover it once, in order, whatever the shares.
TEST(PhaseShares, FollowTheMeasuredSpeedsAndCoverEachRangeOnce) {
  PhaseShares shares;
  EXPECT_DOUBLE_EQ(shares.share(0, 2), 0.5) << "equal before any measurement";
  using Measured = PhaseShares::Measured;
  const std::array<Measured, 2> half_as_fast{Measured{2.0, 1000}, Measured{1.0, 1000}};  // thread 0 half as fast
  for (int call = 0; call < 60; ++call) shares.update(half_as_fast);
  EXPECT_NEAR(shares.share(0, 2), 0.9 / 3.0 + 0.1 / 2.0, PhaseShares::kSlack) << "the speeds are 1 : 2, a tenth held equal";
  EXPECT_NEAR(shares.share(0, 2) + shares.share(1, 2), 1.0, 1e-12);
  const double before = shares.share(0, 2);
  shares.update(std::array<Measured, 2>{Measured{2.0, 1000}, Measured{1.0, 0}});  // thread 1 ran nothing: no measurement
  EXPECT_EQ(shares.share(0, 2), before);
  for (int call = 0; call < 60; ++call)  // speeds that wobble by a few per cent move no piece's end
    shares.update(std::array<Measured, 2>{Measured{call % 2 ? 2.1 : 1.9, 1000}, Measured{1.0, 1000}});
  EXPECT_EQ(shares.share(0, 2), before);
  EXPECT_DOUBLE_EQ(shares.share(0, 3), 1.0 / 3.0) << "another team starts equal";
  for (int call = 0; call < 60; ++call)
    shares.update(std::array<Measured, 3>{Measured{1000.0, 10}, Measured{1.0, 10}, Measured{1.0, 10}});
  EXPECT_GT(shares.share(0, 3), 0.1 / 3.0) << "a tenth of an equal share at least";
  EXPECT_NEAR(shares.share(0, 3) + shares.share(1, 3) + shares.share(2, 3), 1.0, 1e-12);
  for (const std::size_t size : {0u, 1u, 7u, 1000u, 4097u}) {
    const ChunkRange r(100, 100 + size);
    for (const std::size_t pieces : {1u, 2u, 3u}) {
      std::size_t expected_begin = r.begin();
      for (std::size_t j = 0; j < pieces; ++j) {
        const std::size_t begin = shares.piece_begin(r, j, pieces, 3), end = shares.piece_begin(r, j + 1, pieces, 3);
        EXPECT_EQ(begin, expected_begin) << "size " << size << ", piece " << j << " of " << pieces;
        EXPECT_LE(begin, end);
        expected_begin = end;
      }
      EXPECT_EQ(expected_begin, r.end()) << "size " << size << ", " << pieces << " pieces";
    }
  }
}

// A range of a few pieces of work (the hierarchy's eight strips) is cut at the nearest one: with
// thread 0 a little slower, its share under 0.49, it still takes four strips, not three.
TEST(PhaseShares, CutAShortRangeAtTheNearestElement) {
  PhaseShares shares;
  using Measured = PhaseShares::Measured;
  for (int call = 0; call < 60; ++call) shares.update(std::array<Measured, 2>{Measured{8.0 / 7.0, 1000}, Measured{1.0, 1000}});
  // The estimate heads for 0.9 x 7 / 15 + 0.05 = 0.47; the shares follow it once it is kSlack away.
  ASSERT_GT(shares.share(0, 2), 0.46);
  ASSERT_LT(shares.share(0, 2), 0.49);
  EXPECT_EQ(shares.piece_begin(ChunkRange(0, 8), 1, 2, 2), 4u);
  EXPECT_EQ(shares.piece_begin(ChunkRange(0, 1000), 1, 2, 2), static_cast<std::size_t>(1000 * shares.share(0, 2) + 0.5));
}

}  // namespace
}  // namespace drape
