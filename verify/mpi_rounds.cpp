#include "verify/mpi_rounds.hpp"

#include <mpi.h>
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <deque>
#include <limits>
#include <exception>
#include <mutex>
#include <thread>
#include <nlohmann/json.hpp>

#include "asnde/version.hpp"
#include "models/error.hpp"
#include "verify/box_wire.hpp"
#include "verify/branch_and_bound.hpp"

// Every MPI call goes through its profiling name (PMPI_*, which the MPI standard
// defines for every function): Ipopt's sequential MUMPS (libmumps_common_seq,
// libdmumps_seq) exports stub MPI_Init, MPI_Comm_rank, MPI_Finalize, ... for its
// own use, and being loaded first they shadow the real ones (every rank was rank
// 0). The PMPI_ names are the real library's alone.
namespace asnde::mpi {

namespace {

enum Tag : int { kConfig = 1, kReady = 2, kWork = 3, kResult = 4, kError = 5, kExit = 6 };

// An error a worker reports: kind 2 bad input (another checkpoint, another
// build), 3 internal.
void send_error(int kind, const std::string& what) {
  wire::Writer w;
  w.i32(kind);
  w.str(what);
  PMPI_Send(w.bytes().data(), static_cast<int>(w.bytes().size()), MPI_BYTE, 0, kError, MPI_COMM_WORLD);
}

// The next message from `source` (or any), whole.
std::string receive(int source, MPI_Status& st) {
  PMPI_Probe(source, MPI_ANY_TAG, MPI_COMM_WORLD, &st);
  int n = 0;
  PMPI_Get_count(&st, MPI_BYTE, &n);
  std::string buf(static_cast<std::size_t>(n), '\0');
  PMPI_Recv(buf.data(), n, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return buf;
}

[[noreturn]] void rethrow_worker_error(int rank, const std::string& buf) {
  wire::Reader r(buf);
  const int kind = r.i32();
  const std::string what = "MPI rank " + std::to_string(rank) + ": " + r.str();
  if (kind == 2)
    throw InputError("mpirun", "", what,
                     "run every rank on the same checkpoint file and the same asnde-audit build");
  throw InternalError(what);
}

// Sends that complete on their own (rank 0's work, a worker's results): the
// buffers live until MPI is done with them, so that no rank ever blocks in a send
// while its peer blocks in one too.
class Outbox {
 public:
  void send(std::string bytes, int dest, int tag) {
    reap();
    pending_.push_back({std::move(bytes), MPI_REQUEST_NULL});
    Item& it = pending_.back();
    PMPI_Isend(it.bytes.data(), static_cast<int>(it.bytes.size()), MPI_BYTE, dest, tag, MPI_COMM_WORLD, &it.req);
  }
  void reap() {
    while (!pending_.empty()) {
      int flag = 0;
      PMPI_Test(&pending_.front().req, &flag, MPI_STATUS_IGNORE);
      if (!flag) break;
      pending_.pop_front();
    }
  }
  void drain() {
    for (Item& it : pending_) PMPI_Wait(&it.req, MPI_STATUS_IGNORE);
    pending_.clear();
  }

 private:
  struct Item {
    std::string bytes;
    MPI_Request req;
  };
  std::deque<Item> pending_;
};

Outbox& outbox() {
  static Outbox box;
  return box;
}

}  // namespace

bool launched() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE", "MPI_LOCALNRANKS"})
    if (std::getenv(v) != nullptr) return true;
  return false;
}

std::string build_signature() {
  std::string s = std::string("asnde-audit ") + ASNDE_VERSION + "; " + __VERSION__;
#ifdef __AVX512F__
  s += "; avx512f";
#endif
#ifdef __AVX2__
  s += "; avx2";
#endif
#ifdef __FMA__
  s += "; fma";
#endif
  return s;
}

Session::Session(int* argc, char*** argv) {
  if (!launched()) return;
  int provided = 0;
  PMPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  initialized_ = true;
  PMPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  PMPI_Comm_size(MPI_COMM_WORLD, &size_);
}

void Session::release_workers() {
  if (!initialized_ || rank_ != 0 || released_) return;
  released_ = true;
  outbox().drain();
  for (int w = 1; w < size_; ++w) PMPI_Send(nullptr, 0, MPI_BYTE, w, kExit, MPI_COMM_WORLD);
}

Session::~Session() {
  if (!initialized_) return;
  release_workers();
  outbox().drain();
  PMPI_Finalize();
}

void Session::abort(int status) {
  if (initialized_ && size_ > 1) PMPI_Abort(MPI_COMM_WORLD, status);
  std::exit(status);
}

Runner::Runner() {
  int init = 0;
  PMPI_Initialized(&init);
  if (init) PMPI_Comm_size(MPI_COMM_WORLD, &size_);
}

void Runner::begin(const Model& model, const VerifyConfig& config, const Box& domain) {
  chunk_.assign(static_cast<std::size_t>(size_), 1);
  wire::Writer w;
  w.str(build_signature());
  w.str(model.sha256);
  w.str(result_settings(config).dump());
  w.vec(domain.lo);
  w.vec(domain.hi);
  for (int r = 1; r < size_; ++r)
    PMPI_Send(w.bytes().data(), static_cast<int>(w.bytes().size()), MPI_BYTE, r, kConfig, MPI_COMM_WORLD);
  for (int r = 1; r < size_; ++r) {
    MPI_Status st;
    const std::string buf = receive(r, st);
    if (st.MPI_TAG == kError) rethrow_worker_error(r, buf);
    if (st.MPI_TAG != kReady)
      throw InternalError("MPI rank " + std::to_string(r) + " answered out of turn (tag " + std::to_string(st.MPI_TAG) + ")");
    wire::Reader rd(buf);
    chunk_[static_cast<std::size_t>(r)] = std::max(1, rd.i32());
  }
}

void Runner::run_round(const BoxStepper& local, const std::vector<BoxTask>& tasks, std::vector<BoxOutcome>& out,
                       std::vector<char>& skipped, int threads, const RoundHooks& hooks) {
  // The main thread talks to the workers (only it calls MPI); a second thread
  // bounds rank 0's share on `threads` OpenMP threads. Both take the round's
  // boxes in order from one counter, so a worker is sent its next chunk the
  // moment its result is back, whatever rank 0 is bounding.
  const std::size_t N = tasks.size();
  std::mutex mu;
  std::size_t next = 0;
  std::atomic<std::size_t> done{0};
  auto out_of_time = [&] { return hooks.out_of_time && hooks.out_of_time(); };
  // Up to `want` boxes from the counter: [first, first + count); 0 when none is
  // left or the time is up (then the rest are skipped).
  auto grab = [&](std::size_t want, std::size_t& first) -> std::size_t {
    std::lock_guard<std::mutex> lock(mu);
    if (next < N && out_of_time()) {
      for (std::size_t i = next; i < N; ++i) skipped[i] = 1;
      next = N;
    }
    if (next >= N) return 0;
    first = next;
    const std::size_t count = std::min(want, N - next);
    for (std::size_t i = first; i < first + count; ++i) skipped[i] = 0;
    next += count;
    return count;
  };

  int in_flight = 0;
  auto give = [&](int r) {
    std::size_t first = 0;
    const std::size_t count = grab(static_cast<std::size_t>(chunk_[static_cast<std::size_t>(r)]), first);
    if (count == 0) return;
    wire::Writer w;
    w.u64(first);
    w.u64(count);
    for (std::size_t i = first; i < first + count; ++i) wire::put(w, tasks[i]);
    outbox().send(w.take(), r, kWork);
    ++in_flight;
  };
  auto take = [&](const MPI_Status& probed) {
    MPI_Status st;
    const std::string buf = receive(probed.MPI_SOURCE, st);
    if (st.MPI_TAG == kError) rethrow_worker_error(st.MPI_SOURCE, buf);
    if (st.MPI_TAG != kResult) throw InternalError("MPI rank " + std::to_string(st.MPI_SOURCE) + " answered out of turn");
    wire::Reader r(buf);
    const std::size_t first = r.u64(), count = r.u64();
    if (first + count > N) throw InternalError("MPI rank " + std::to_string(st.MPI_SOURCE) + " sent boxes of no round");
    for (std::size_t i = first; i < first + count; ++i) out[i] = wire::get_outcome(r);
    done += count;
    --in_flight;
    give(st.MPI_SOURCE);
  };

  // Two chunks in flight per worker: it starts the second while rank 0 reads the first.
  for (int depth = 0; depth < 2; ++depth)
    for (int r = 1; r < size_; ++r) give(r);

  std::atomic<bool> local_done{false};
  std::exception_ptr local_error;
  std::thread compute([&] {
    std::mutex err_mu;
#pragma omp parallel num_threads(std::max(1, threads))
    for (;;) {
      std::size_t i = 0;
      if (grab(1, i) == 0) break;
      try {
        out[i] = local.step(tasks[i]);
        ++done;
      } catch (...) {
        std::lock_guard<std::mutex> lock(err_mu);
        if (!local_error) local_error = std::current_exception();
        skipped[i] = 1;
      }
    }
    local_done = true;
  });
  // The main thread's loop: results as they come, progress now and then.
  try {
    while (in_flight > 0 || !local_done) {
      int flag = 0;
      MPI_Status st;
      if (in_flight > 0) PMPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
      if (flag) {
        take(st);
        continue;
      }
      outbox().reap();
      if (hooks.progress) hooks.progress(done.load());
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  } catch (...) {
    {
      std::lock_guard<std::mutex> lock(mu);
      next = N;  // the compute thread stops after its current box
    }
    compute.join();
    throw;
  }
  compute.join();
  if (local_error) std::rethrow_exception(local_error);
}

Spread::Spread() {
  int init = 0;
  PMPI_Initialized(&init);
  if (init) {
    PMPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    PMPI_Comm_size(MPI_COMM_WORLD, &size_);
  }
}

std::vector<std::string> Spread::gather(const std::string& bytes) {
  if (size_ == 1) return {bytes};
  const int mine = static_cast<int>(bytes.size());
  std::vector<int> sizes(static_cast<std::size_t>(size_), 0), offsets(static_cast<std::size_t>(size_), 0);
  PMPI_Gather(&mine, 1, MPI_INT, sizes.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::string all;
  if (rank_ == 0) {
    long total = 0;
    for (int r = 0; r < size_; ++r) offsets[static_cast<std::size_t>(r)] = static_cast<int>(total), total += sizes[static_cast<std::size_t>(r)];
    if (total > std::numeric_limits<int>::max()) throw InternalError("sample: a chunk's results exceed 2 GB; lower the chunk size");
    all.resize(static_cast<std::size_t>(total));
  }
  PMPI_Gatherv(bytes.data(), mine, MPI_BYTE, all.data(), sizes.data(), offsets.data(), MPI_BYTE, 0, MPI_COMM_WORLD);
  std::vector<std::string> out;
  if (rank_ == 0)
    for (int r = 0; r < size_; ++r)
      out.push_back(all.substr(static_cast<std::size_t>(offsets[static_cast<std::size_t>(r)]),
                               static_cast<std::size_t>(sizes[static_cast<std::size_t>(r)])));
  return out;
}

void serve(const Model& model, int threads) {
  const int t = threads > 0 ? threads : omp_get_max_threads();
  std::unique_ptr<VerifyConfig> config;
  std::unique_ptr<BoxStepper> stepper;
  Box domain;
  for (;;) {
    MPI_Status st;
    const std::string buf = receive(0, st);
    try {
      if (st.MPI_TAG == kExit) break;
      if (st.MPI_TAG == kConfig) {
        wire::Reader r(buf);
        const std::string sig = r.str(), sha = r.str(), settings = r.str();
        if (sig != build_signature())
          throw InputError("mpirun", "", "rank 0 runs " + sig + ", this rank " + build_signature());
        if (sha != model.sha256)
          throw InputError(model.file, "", "rank 0 verifies a checkpoint with SHA-256 " + sha + ", this rank " +
                                               model.file + " with SHA-256 " + model.sha256);
        stepper.reset();
        config = std::make_unique<VerifyConfig>();
        apply_result_settings(nlohmann::json::parse(settings), *config, "rank 0's settings");
        config->threads = t;
        domain.lo = r.vec();
        domain.hi = r.vec();
        stepper = std::make_unique<BoxStepper>(model, *config, domain);
        wire::Writer w;
        w.i32(t);
        outbox().send(w.take(), 0, kReady);
        continue;
      }
      if (st.MPI_TAG != kWork || !stepper) throw InternalError("a message out of turn from rank 0");
      wire::Reader r(buf);
      const std::size_t first = r.u64(), count = r.u64();
      std::vector<BoxTask> tasks(count);
      for (BoxTask& task : tasks) task = wire::get_task(r);
      std::vector<BoxOutcome> out(count);
      std::vector<char> skipped(count, 0);
      step_all(*stepper, tasks.data(), count, out.data(), skipped.data(), t);
      wire::Writer w;
      w.u64(first);
      w.u64(count);
      for (const BoxOutcome& o : out) wire::put(w, o);
      outbox().send(w.take(), 0, kResult);
    } catch (const InputError& e) {
      send_error(2, e.problem());
    } catch (const std::exception& e) {
      send_error(3, e.what());
    }
  }
  outbox().drain();
}

}  // namespace asnde::mpi
