#pragma once
// The branch and bound over MPI ranks (OpenMPI from Debian; built when CMake
// finds MPI, in the library asnde_mpi, which only the command-line tool links).
//
// Rank 0 runs the branch and bound as a single process does: its queue, its
// leaves, its state file and its certificate. Each round's boxes are bounded by
// every rank: rank 0 hands out chunks of consecutive boxes (a rank's chunk is as
// many boxes as it has threads), two per worker in flight so that no worker waits
// for the next, another chunk to a worker as soon as its result is back, and
// bounds chunks itself in between (dynamic load balancing: box costs differ by
// orders of magnitude across a region). The outcomes are applied in batch order
// on rank 0, so the result under a box budget is the single process's for any
// rank and thread count; a state file written at K ranks resumes at any other.
//
// Messages (box_wire.hpp) carry doubles bit for bit. Every rank must run the same
// build (checked: version, compiler, instruction set) on the same checkpoint
// (checked: SHA-256), each loading it itself.
#include <string>

#include "models/checkpoint.hpp"
#include "sampling/sampler.hpp"
#include "verify/box_step.hpp"

namespace asnde::mpi {

/// True when the environment shows an MPI launcher (mpirun, srun) started this
/// process; MPI is initialized only then.
bool launched();

/// MPI for the life of the process: initialized (MPI_THREAD_FUNNELED: only the
/// main thread calls MPI) when launched(), otherwise a single rank 0 of 1.
class Session {
 public:
  Session(int* argc, char*** argv);
  ~Session();  ///< rank 0 releases the workers (release_workers), then MPI_Finalize
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  /// Rank 0: tells every worker to return from serve() (idempotent).
  void release_workers();
  /// Ends every rank's process with this status: after an error on one rank the
  /// others would wait for it forever.
  [[noreturn]] void abort(int status);

 private:
  bool initialized_ = false, released_ = false;
  int rank_ = 0, size_ = 1;
};

/// Rank 0's round runner: spreads each round over every rank of the session.
class Runner : public RoundRunner {
 public:
  Runner();
  void begin(const Model& model, const VerifyConfig& config, const Box& domain) override;
  int ranks() const override { return size_; }
  void run_round(const BoxStepper& local, const std::vector<BoxTask>& tasks, std::vector<BoxOutcome>& out,
                 std::vector<char>& skipped, int threads, const RoundHooks& hooks) override;

 private:
  int size_ = 1;
  std::vector<int> chunk_;  // boxes per chunk, per rank
};

/// `mpirun -n K asnde-audit sample`: block b of every chunk is rank b mod K's;
/// rank 0 gathers and combines them (sampling/sampler.hpp).
class Spread : public BlockSpread {
 public:
  Spread();
  bool owns(std::size_t block) const override { return static_cast<int>(block % static_cast<std::size_t>(size_)) == rank_; }
  bool is_root() const override { return rank_ == 0; }
  std::vector<std::string> gather(const std::string& bytes) override;

 private:
  int rank_ = 0, size_ = 1;
};

/// Ranks > 0: bound the boxes rank 0 sends, on `threads` threads (0: the OpenMP
/// default), until it releases them.
void serve(const Model& model, int threads);

/// What a rank's build is: ranks of one run must agree on it bit for bit.
std::string build_signature();

}  // namespace asnde::mpi
