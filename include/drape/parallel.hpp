#pragma once
// How the core splits its loops over threads. A loop too small to split runs on the calling thread
// without entering the scheduler, which has a price of its own: over 16k trivial elements a
// tbb::parallel_for on one thread took 10.6 us where the plain loop took 7.0 (2-core machine), as
// much as a 32 x 32 cloth's loop, and a substep runs some twenty loops. Results never depend on the
// split: every loop that uses these writes each element from one iteration only, and the
// reductions are exact (counts, maxima) or split the same way for any thread count.
#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <thread>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace drape {

using ChunkRange = tbb::blocked_range<std::size_t>;

/// How parallel_chunks and parallel_each cut a range among the threads.
enum class Split {
  AsAsked,  ///< as the threads ask for work (TBB's auto partitioner): for uneven work per element
  /// One contiguous piece per thread (TBB's static partitioner), the same pieces in every call:
  /// for loops whose elements all take about the same time, run one after another over the same
  /// vertices (the hierarchy's weighing, level by level), so each thread meets the same vertices
  /// again in its own cache. Loops that follow each other many times a substep (a group's colours)
  /// are phases of parallel_phases instead, which keeps the pieces the same too.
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

/// The threads a loop may use now: the arena's, within the global thread limit.
inline std::size_t threads_allowed() {
  return std::min<std::size_t>(static_cast<std::size_t>(tbb::this_task_arena::max_concurrency()),
                               tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
}

/// What parallel_phases counts for one phase: its pieces claimed (a bit each) and finished.
struct PhaseCounters {
  alignas(64) std::atomic<std::uint64_t> claimed{0};
  std::atomic<std::uint32_t> done{0};
};

/// run(k, range_of(k)) over phases k = 0 .. phases - 1 in order, on the calling thread: what
/// parallel_phases does on one thread, for work too short to share.
template <class RangeOf, class Run>
void serial_phases(std::size_t phases, RangeOf&& range_of, Run&& run) {
  for (std::size_t k = 0; k < phases; ++k) {
    const ChunkRange r = range_of(k);
    if (!r.empty()) run(k, r);
  }
}
/// How parallel_phases cuts its phases among the threads, kept from one call to the next: each
/// thread's share of every phase in proportion to the elements per second it ran in the calls
/// before. This host's two cores are not always equally fast (one runs memory-bound loops up to
/// 1.6 times slower than the other, for seconds at a time), and with equal pieces the faster
/// thread waits for the slower at every phase. Where the pieces end changes no result.
class PhaseShares {
 public:
  static constexpr std::size_t kMaxTeam = 64;
  static constexpr double kSlack = 0.02;  ///< how far the speeds' estimate moves before the shares follow
  /// What piece j of the phases ran in one call: its elements and the seconds they took. One line
  /// each: the threads add to their own pieces' while the others run.
  struct alignas(64) Measured {
    double seconds = 0.0;
    std::size_t elements = 0;
  };
  /// The share of thread j out of `team` (equal until a call with that team has been measured).
  double share(std::size_t j, std::size_t team) const { return team_ == team ? share_[j] : 1.0 / static_cast<double>(team); }
  /// Where piece j of `pieces` (a piece per thread, or fewer) of range r begins: the shares' sum
  /// before it, the same for every thread; piece `pieces` begins at r.end().
  std::size_t piece_begin(const ChunkRange& r, std::size_t j, std::size_t pieces, std::size_t team) const {
    if (j >= pieces) return r.end();
    if (pieces != team) return r.begin() + r.size() * j / pieces;
    double before = 0.0;
    for (std::size_t i = 0; i < j; ++i) before += share(i, team);
    // Rounded: a range of a few pieces of work (the hierarchy's strips) stays cut in the middle
    // while the shares move about a half.
    return r.begin() + std::min(r.size(), static_cast<std::size_t>(before * static_cast<double>(r.size()) + 0.5));
  }
  /// Moves the estimate of the threads' speeds a quarter of the way to those measured
  /// (measured[j]: piece j's), each mixed with a tenth of an equal share so that
  /// no piece shrinks to nothing on one bad measurement, and not at all where a piece measured
  /// nothing. The shares follow the estimate only once it is more than kSlack away: a piece's end
  /// that moves on every call would move its vertices between the threads' caches on every call.
  void update(std::span<const Measured> measured) {
    const std::size_t team = measured.size();
    if (team < 2 || team > kMaxTeam) return;
    std::array<double, kMaxTeam> speed{};
    double total = 0.0;
    for (std::size_t j = 0; j < team; ++j) {
      if (!(measured[j].seconds > 0.0) || measured[j].elements == 0) return;
      speed[j] = static_cast<double>(measured[j].elements) / measured[j].seconds;
      total += speed[j];
    }
    const double equal = 1.0 / static_cast<double>(team);
    if (team_ != team) {
      team_ = team;
      share_.fill(equal);
      estimate_.fill(equal);
    }
    double drift = 0.0;
    for (std::size_t j = 0; j < team; ++j) {
      estimate_[j] = 0.75 * estimate_[j] + 0.25 * (0.9 * speed[j] / total + 0.1 * equal);
      drift = std::max(drift, std::abs(estimate_[j] - share_[j]));
    }
    if (drift > kSlack) share_ = estimate_;
  }

 private:
  std::array<double, kMaxTeam> share_{}, estimate_{};
  std::size_t team_ = 0;  ///< the team the shares are for (0: none measured yet)
};

/// run(k, ChunkRange) over phases k = 0 .. counters.size() - 1 in order, each phase's range
/// (range_of(k), a ChunkRange) cut into one piece per thread, sized by `shares` (which this call
/// updates): piece j of every phase goes to the same thread while all take part (each meets its
/// own vertices again, in its own cache), and a phase begins only once every piece of the one
/// before it is done. For phases whose elements are independent of each other and depend on the
/// phase before (a group's colours): the threads enter the scheduler once for all phases and wait
/// for each other with an atomic counter per phase, where a parallel_chunks per phase costs a
/// wake-up and a join each.
/// Never waits on a thread that has not started: a thread claims each piece it finds unclaimed,
/// its own first, so one thread alone runs them all. Pieces hold at least `grain` elements.
template <class RangeOf, class Run>
void parallel_phases(std::span<PhaseCounters> counters, PhaseShares& shares, std::size_t grain, RangeOf&& range_of,
                     Run&& run) {
  const std::size_t team = std::min<std::size_t>(threads_allowed(), PhaseShares::kMaxTeam);
  const std::size_t phases = counters.size();
  if (team <= 1) return serial_phases(phases, range_of, run);
  auto pieces_of = [&](const ChunkRange& r) {
    return std::clamp<std::size_t>(r.size() / std::max<std::size_t>(grain, 1), 1, team);
  };
  for (PhaseCounters& c : counters) {
    c.claimed.store(0, std::memory_order_relaxed);
    c.done.store(0, std::memory_order_relaxed);
  }
  // The pieces cut by the shares, piece by piece: piece j of every phase is its own thread's
  // unless another took it over. One thread runs piece j of a phase, after every piece of the
  // phase before: the sums need no atomics.
  std::array<PhaseShares::Measured, PhaseShares::kMaxTeam> measured{};
  auto take_part = [&](std::size_t own) {
    std::size_t pieces = 0;  // of the phase before
    for (std::size_t k = 0; k < phases; ++k) {
      if (k > 0) {
        for (int spins = 0; counters[k - 1].done.load(std::memory_order_acquire) < pieces; ++spins) {
#if defined(__SSE2__)
          _mm_pause();
#endif
          if (spins > 4096) std::this_thread::yield();  // the other thread was descheduled
        }
      }
      const ChunkRange r = range_of(k);
      pieces = pieces_of(r);
      for (std::size_t q = 0; q < pieces; ++q) {
        const std::size_t j = (own + q) % pieces;
        const std::uint64_t bit = std::uint64_t{1} << j;
        if (counters[k].claimed.fetch_or(bit, std::memory_order_relaxed) & bit) continue;
        const std::size_t begin = shares.piece_begin(r, j, pieces, team), end = shares.piece_begin(r, j + 1, pieces, team);
        if (begin != end) {
          const auto start = std::chrono::steady_clock::now();
          run(k, ChunkRange(begin, end, grain));
          if (pieces == team) {
            measured[j].seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            measured[j].elements += end - begin;
          }
        }
        counters[k].done.fetch_add(1, std::memory_order_release);
      }
    }
  };
  tbb::parallel_for(std::size_t{0}, team, std::size_t{1}, [&](std::size_t) {
    take_part(static_cast<std::size_t>(tbb::this_task_arena::current_thread_index()) % team);
  }, tbb::simple_partitioner());
  shares.update(std::span(measured).first(team));
}

/// Runs work in an arena of its own: with the calling thread as its only worker (the loops inside
/// run as under a one-thread limit and wake no other thread), or, with EveryThread, on all the
/// threads the global limit allows, also when called from inside a one-thread arena. Setting the
/// arena up takes about 2 ms, on the first run or ahead of it with prepare(): keep one per
/// long-lived object (a Stepper), not per call.
class Arena {
 public:
  enum Workers { CallingThreadOnly, EveryThread };
  explicit Arena(Workers workers)
      : arena_(workers == CallingThreadOnly ? 1 : tbb::task_arena::automatic, 1) {}
  void prepare() { arena_.initialize(); }
  template <class F>
  void run(F&& f) {
    arena_.execute(f);
  }

 private:
  tbb::task_arena arena_;
};

}  // namespace drape
