#pragma once
// How the core splits its loops over threads. A loop too small to split runs on the calling thread
// without entering the scheduler, which has a price of its own: over 16k trivial elements a
// tbb::parallel_for on one thread took 10.6 us where the plain loop took 7.0 (2-core machine), as
// much as a 32 x 32 cloth's loop, and a substep runs some twenty loops. Results never depend on the
// split: every loop that uses these writes each element from one iteration only, and the
// reductions are exact (counts, maxima) or split the same way for any thread count.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include <cstddef>

namespace drape {

using ChunkRange = tbb::blocked_range<std::size_t>;

/// How parallel_chunks and parallel_each cut a range among the threads.
enum class Split {
  AsAsked,  ///< as the threads ask for work (TBB's auto partitioner): for uneven work per element
  /// One contiguous piece per thread (TBB's static partitioner), the same pieces in every call:
  /// for loops whose elements all take about the same time (a colour of constraints), so each
  /// thread meets the same vertices again, in its own cache, colour after colour and pass after pass.
  Even,
};

/// body(ChunkRange) over [begin, end) in chunks of at least `grain` elements: in parallel, or at once
/// on this thread when the range is no bigger than one split would leave.
template <Split split = Split::AsAsked, class Body>
void parallel_chunks(std::size_t begin, std::size_t end, std::size_t grain, Body&& body) {
  const ChunkRange all(begin, end, grain);
  if (!all.is_divisible()) {
    if (!all.empty()) body(all);
    return;
  }
  if constexpr (split == Split::Even) tbb::parallel_for(all, body, tbb::static_partitioner());
  else tbb::parallel_for(all, body);
}

/// f(i) for every i in [begin, end), chunked as parallel_chunks does.
template <Split split = Split::AsAsked, class F>
void parallel_each(std::size_t begin, std::size_t end, std::size_t grain, F&& f) {
  parallel_chunks<split>(begin, end, grain, [&](const ChunkRange& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) f(i);
  });
}

/// body(ChunkRange, T) -> T folded over [begin, end) from `identity`, chunks joined with `join`.
/// Only for exact, order-free joins (integer sums, maxima): a float sum would depend on the split.
template <class T, class Body, class Join>
T parallel_fold(std::size_t begin, std::size_t end, std::size_t grain, T identity, Body&& body, Join&& join) {
  const ChunkRange all(begin, end, grain);
  if (!all.is_divisible()) return all.empty() ? identity : body(all, identity);
  return tbb::parallel_reduce(all, identity, body, join);
}

/// parallel_fold for any join, floating-point sums too: the range is split the same way whatever
/// the thread count (tbb::parallel_deterministic_reduce), so the result is the same to the bit.
template <class T, class Body, class Join>
T parallel_deterministic_fold(std::size_t begin, std::size_t end, std::size_t grain, T identity, Body&& body,
                              Join&& join) {
  const ChunkRange all(begin, end, grain);
  if (!all.is_divisible()) return all.empty() ? identity : body(all, identity);
  return tbb::parallel_deterministic_reduce(all, identity, body, join);
}

/// Runs work with the calling thread as its only worker: the loops inside run as under a
/// one-thread limit and wake no other thread. Setting the arena up takes about 2 ms, on the first
/// run or ahead of it with prepare(): keep one per long-lived object (a Stepper), not per call.
class CallingThreadOnly {
 public:
  void prepare() { arena_.initialize(); }
  template <class F>
  void run(F&& f) {
    arena_.execute(f);
  }

 private:
  tbb::task_arena arena_{1, 1};
};

}  // namespace drape
