#pragma once
// One step of the branch and bound (branch_and_bound.hpp): what bounding one
// queued box gives — its bounds, its verdict or the boxes that replace it, its
// decided udot pieces and sub-boxes, its cut — computed from the box and its
// parent's bounds alone, without touching the run's queue or leaves. The run
// applies the outcomes of a round in batch order; who computed them (this
// thread, another thread, another MPI rank: verify/mpi_rounds.hpp) does not
// change them, which is what makes the result independent of the thread and
// rank counts.
#include <Eigen/Dense>

#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "models/checkpoint.hpp"
#include "models/residual.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/box_bounds.hpp"

namespace asnde {

struct VerifyConfig;
enum class Verdict;

/// A queued box as a round bounds it: its coordinates and the bounds its parent
/// proved over it (they hold on it too).
struct BoxTask {
  Eigen::VectorXd lo, hi;
  BoxBounds parent;
};

/// What bounding one box gives.
struct BoxOutcome {
  BoxBounds b;
  int decided_by = 0;
  Eigen::VectorXd score;
  int axis = -1;  ///< the split axis of an undecided box (-1: a leaf)
  struct Kid {
    Eigen::VectorXd lo, hi;
    double volume_share = 0;  ///< of the box's volume
    BoxBounds bounds;         ///< proven over the kid (its parent's, or its udot piece's)
    std::shared_ptr<const CutSlices> cut;  ///< its udot piece's cut, if any
    /// `bounds` are what the parent's forms prove over the kid, without bounds
    /// inherited from further up: recheck and resume prove them again from the
    /// same forms (the parent's box).
    bool from_forms = false;
  };
  /// The boxes that go to the queue in its place (its halves, or with look-ahead finer).
  std::vector<Kid> kids;
  struct Piece {
    Eigen::VectorXd lo, hi;
    double volume_share = 0;
    Verdict verdict{};
    BoxBounds bounds;
    bool from_forms = false;  ///< decided by the box's forms restricted to it
  };
  /// udot pieces and sub-boxes that are leaves: decided, or too narrow to split.
  std::vector<Piece> leaf_pieces;
  std::size_t sub_boxes = 0;             ///< kids bounded from the box's forms
  std::shared_ptr<const CutSlices> cut;  ///< an undecided box's own cut
  bool centre_violates = false;          ///< the centre is a proven violation
  double centre_r_lower = 0;
  Eigen::VectorXd centre;
};

/// r_upper <= 0 (certified) or r_lower > 0 (violated).
inline bool box_decided(const BoxBounds& b) { return b.r_upper <= 0 || b.r_lower > 0; }

/// The splitter: the splittable axis (wider than min_width relative to the
/// domain's width) of largest score, or without scores of largest relative
/// width; -1 when none is splittable.
int split_axis(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, const Box& domain, const Eigen::VectorXd& score,
               double min_width);

/// Bounds boxes for one run: holds the run's settings, the region's domain (for
/// relative widths) and a point evaluator. Thread-safe (const).
class BoxStepper {
 public:
  BoxStepper(const Model& model, const VerifyConfig& config, const Box& domain);
  ~BoxStepper();
  BoxStepper(const BoxStepper&) = delete;
  BoxStepper& operator=(const BoxStepper&) = delete;

  BoxOutcome step(const BoxTask& task) const;

  const Model& model() const { return model_; }
  const Box& domain() const { return domain_; }

 private:
  std::shared_ptr<const CutSlices> cuts_of(const LongBoxForms& forms, const Eigen::VectorXd& lo,
                                           const Eigen::VectorXd& hi, const BoxBounds& b) const;

  const Model& model_;
  std::unique_ptr<VerifyConfig> config_;
  Box domain_;
  EvalOptions opts_;
  ResidualEvaluator evaluator_;
};

/// What a round may ask while its boxes are bounded (both optional).
struct RoundHooks {
  /// True once the run's time is up: boxes not yet started are then skipped.
  std::function<bool()> out_of_time;
  /// Called now and then from the calling thread with the boxes bounded so far.
  std::function<void(std::size_t done)> progress;
};

/// Bounds tasks[0, count) on `threads` OpenMP threads (dynamic schedule):
/// out[i] = stepper.step(tasks[i]), or skipped[i] = 1 for the tasks not started
/// once hooks.out_of_time() turned true. Returns the number bounded.
std::size_t step_all(const BoxStepper& stepper, const BoxTask* tasks, std::size_t count, BoxOutcome* out,
                     char* skipped, int threads, const RoundHooks& hooks = {});

/// Who bounds a round's boxes. The default (a null VerifyConfig::runner) bounds
/// them on this process's threads with step_all; verify/mpi_rounds.hpp spreads
/// them over MPI ranks. Every outcome must be BoxStepper::step's for its task.
class RoundRunner {
 public:
  virtual ~RoundRunner() = default;
  /// Before a run's first round: the run's settings and the region's domain.
  virtual void begin(const Model& model, const VerifyConfig& config, const Box& domain) = 0;
  /// The processes that bound boxes (for the record).
  virtual int ranks() const = 0;
  /// Bounds one round: out[i] for every task, or skipped[i] = 1 (see step_all).
  virtual void run_round(const BoxStepper& local, const std::vector<BoxTask>& tasks, std::vector<BoxOutcome>& out,
                         std::vector<char>& skipped, int threads, const RoundHooks& hooks) = 0;
};

}  // namespace asnde
