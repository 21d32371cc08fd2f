#pragma once
// Branch and bound over a region of z = (x, u, udot) (a box, or a union of
// cells): proves, box by box, S <= 0 everywhere in the box (certified),
// lambda_max(S) > 0 everywhere in the box (violated), or neither within the
// budget (undecided).
//
// Small strategy pieces (after IBEX's bisector / cell buffer):
//  * the bounder (box_bounds.hpp): affine forms (affine_bounds.hpp), plain
//    interval propagation (residual_bounds.hpp), or the best of both per box;
//  * the splitter: with the second-order forms and udot at the vertices, the
//    (x, u) coordinate whose halving shrinks the nonlinear part of S the most
//    (its monomials' coefficients, the rest shared by width in the networks'
//    units, nonlinear_axis_weights; curvature_split_score in box_forms.cpp);
//    otherwise the coordinate with the largest width x sensitivity, read off
//    the affine form of S (its coefficient of a symbol is the half-width times
//    the partial derivative), the nonlinear remainder shared among the (x, u)
//    coordinates the same way; with the interval bounder alone, the widest
//    coordinate relative to the domain;
//  * the queue order: the largest box (default; the volume its cut leaves
//    undecided), the box whose parent was closest to a verdict per volume, or
//    the largest proven upper bound; ties by creation order.
// Work proceeds in rounds: the next batch of boxes is taken from the queue,
// bounded in parallel, and the outcomes are applied serially in batch order, so
// the result is identical for any thread count. A box whose centre is a proven
// violation (an interval evaluation at that single point with a positive lower
// bound) is never certified; the best such point is the reported counterexample.
// The state between rounds (queue, leaves, counters) can be written to a file and
// resumed from, which reaches the same result as an uninterrupted run.
//
// Soundness: a verdict rests only on the outward-rounded enclosures; floating-
// point sampling never certifies anything.
#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "models/checkpoint.hpp"
#include "models/residual.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/box_bounds.hpp"
#include "verify/box_step.hpp"

namespace asnde {

/// What is verified: a union of boxes over z (cells that do not overlap).
struct Region {
  std::string kind = "box";   ///< "box" or "tube"
  std::vector<Box> cells;     ///< the boxes, disjoint up to their faces
  Box domain;                 ///< the checkpoint's domain box (for relative widths)
  double volume_fraction_of_domain = 1;
  // tube settings, for the record
  std::string data_file, data_sha256;
  int cells_per_axis = 0, dilate = 0;
  /// A shard of the region (verify/shards.hpp): cells are then its units of the
  /// region the other fields describe; shard_count 0: not a shard.
  int shard_index = 0, shard_count = 0;
  std::size_t shard_units = 0;  ///< the region's units for shard_count shards
};

/// The domain box as a region.
Region box_region(const Model& model);

struct VerifyProgress {
  std::size_t boxes = 0, queued = 0;
  double certified = 0, violated = 0, undecided = 0, elapsed_s = 0;
};

enum class QueueOrder { kDecide, kVolume, kWorst };
std::optional<QueueOrder> parse_queue_order(const std::string& name);
const char* queue_order_name(QueueOrder o);

struct VerifyConfig {
  /// Boxes bounded before stopping, rounded up to whole rounds of `batch`.
  /// Default: 200000.
  std::size_t max_boxes = 200000;
  /// Wall-clock limit in seconds for this run (a resumed run starts its own
  /// clock); 0 = none. Default: 60.
  double time_limit = 60;
  /// Smallest box width relative to the domain's, per axis, below which a box is
  /// not split further. Default: 1e-6.
  double min_width = 1e-6;
  /// OpenMP threads; 0 = the OpenMP default. Results do not depend on it (unless
  /// the time limit stops the run).
  int threads = 0;
  /// Boxes bounded per round. Default: 256.
  std::size_t batch = 256;
  /// Drop the dM/du udot term from Mdot (the paper's ablation iv). Default: false.
  bool drop_dMdu_udot = false;
  /// The affine bounder's settings (fresh symbols, order reduction, carried
  /// forms, second order): recorded in the state file and the certificate.
  BounderOptions affine;
  /// The evaluation options every bound of this run uses.
  EvalOptions eval_options() const { return EvalOptions{drop_dMdu_udot, affine}; }
  /// Which bounder. Default: affine (bench_verify: on the shipped and benchmark
  /// checkpoints interval propagation never decided a box the affine bounder left
  /// undecided, and costs time; `best` runs both).
  Bounder bounder = Bounder::kAffine;
  /// Which box next: volume (default): the largest box; decide: the largest
  /// volume per closeness of the parent's bounds to a verdict,
  /// min(r_upper, -r_lower) / (r_upper - r_lower); worst: the largest upper
  /// bound (r_upper_bound drops fastest). With cuts, decide and volume count only
  /// the volume the box's cut leaves undecided (what bounding it can still gain).
  /// With joint cuts, on the trained Duffing box at 30000 boxes, volume left
  /// 2.901% undecided against decide's 3.022% (README).
  QueueOrder order = QueueOrder::kVolume;
  /// Look-ahead splitting: a child whose centre value |r(c)| is below a quarter
  /// of its parent's bound gap (r_upper - r_lower) is split again at once instead
  /// of being bounded, since bounds over it cannot be expected to exclude 0
  /// (the gap shrinks at best quadratically, by 4, per split); its halves are
  /// checked the same way against a quarter of that (two levels). Only which
  /// boxes are bounded changes; every verdict still rests on a box's own bounds.
  /// Default: true (bench_verify measures it).
  bool look_ahead = true;
  /// udot pieces: an undecided box is also bounded on pieces of its udot range
  /// from the same evaluation of the networks (S is affine in udot); decided
  /// pieces become leaves, the undecided ones are split along (x, u). Only with
  /// the carried affine bounder and m <= 4. Default: true (measured against
  /// --no-udot-pieces in the README).
  bool udot_pieces = true;
  /// Parent forms: the boxes an undecided box is split into are first bounded
  /// from its own forms restricted to them (LongBoxForms::sub_box_bounds, no
  /// network evaluation); those decided so become leaves that record the box
  /// whose forms decided them, the rest are queued with these bounds. A box
  /// whose forms' limits (SubBoxLimiter) show they cannot decide it is not
  /// bounded so and is queued with its parent's bounds, except in the worst
  /// order. Only with the carried affine bounder. Default: true (measured
  /// against --no-parent-forms in the README).
  bool parent_forms = true;
  /// Cuts: an undecided box's forms are also bounded on the two sides of a
  /// plane through its (x, u) symbols, normal to the direction in which r grows
  /// (LongBoxForms::cut); where they prove one side certified or violated, the
  /// shares of the box's kids left undecided at the end in those parts count as
  /// certified and violated volume. For n = 2 with the carried affine bounder.
  /// Default: true (measured against --no-cuts in the README).
  bool cuts = true;
  /// 0 (default): each box's cut is a plane in (x, u, udot) (a joint cut,
  /// FormsCut), so that a box whose r changes sign with udot is cut too. N >= 1:
  /// sliced cuts, a plane in (x, u) per slice of the udot range (N equal slices
  /// along the widest udot coordinate, udot at each slice's vertices); 1: one
  /// over the whole range. Measured in the README.
  int cut_slices = 0;
  /// After the search, up to this many boxes are bounded to tighten the proven
  /// ISS constants: the certified leaves that set (or come closest to) the worst
  /// m_lo, m_hi, b_u or b_w are halved along their widest (x, u) axis, and the
  /// halves kept where each is certified by its own bounds. Volumes and verdicts
  /// do not change. Within the same time limit as the search. Default: 0 (off).
  std::size_t refine_boxes = 0;
  /// On resume: the settings the command line gave explicitly (by their state
  /// file names: "cuts", "min_width", ...). The state's own settings are taken
  /// for the others; one given here that differs from the state's is refused.
  std::vector<std::string> explicit_settings;
  /// Write the state to this file every `checkpoint_every` seconds ("" = never).
  std::string state_file;
  double checkpoint_every = 0;
  /// Called after every round (progress display).
  std::function<void(const VerifyProgress&)> progress;
  /// Who bounds each round's boxes (box_step.hpp); null: this process's threads.
  /// Not a setting: the result is the same whoever bounds them.
  RoundRunner* runner = nullptr;
  /// Polled between rounds; true stops the run with stop_reason "interrupted"
  /// (the Python module's Ctrl-C). Not a setting.
  std::function<bool()> stop_requested;
};

enum class Verdict { kCertified, kViolated, kUndecided };
const char* verdict_name(Verdict v);

struct LeafBox {
  Eigen::VectorXd lo, hi;
  Verdict verdict = Verdict::kUndecided;
  BoxBounds bounds;   ///< the box's own, or its parent's for a box never bounded
  double volume = 0;  ///< fraction of the region's volume
  /// When the bounds come from the forms of a box that contains this one
  /// (VerifyConfig::parent_forms), that box; empty when they are the box's own.
  Eigen::VectorXd forms_lo, forms_hi;
  /// An undecided leaf's cut (its own, or its parent's for a box never bounded;
  /// VerifyConfig::cuts), and the shares of its volume in the cut's certified
  /// and violated parts, which count as certified and violated volume.
  std::shared_ptr<const CutSlices> cut;
  double cut_certified = 0, cut_violated = 0;
};

struct VerifyResult {
  VerifyConfig config;
  Region region;
  double certified_fraction = 0, violated_fraction = 0, undecided_fraction = 0;
  double r_upper_bound = 0;          ///< proven: lambda_max(S) <= this on the whole region
  bool have_counterexample = false;  ///< a point proven to violate
  Eigen::VectorXd counterexample;
  double counterexample_r_lower = 0;  ///< proven lower bound of r at the counterexample
  /// Proven over the whole region (min / max over the leaves).
  BoxBounds region_bounds;
  /// Proven over the certified boxes only (where the ISS theorem applies).
  BoxBounds certified_bounds;
  std::size_t boxes = 0;              ///< boxes bounded
  std::size_t decided_by_affine = 0, decided_by_interval = 0;
  std::size_t sub_boxes = 0;          ///< boxes bounded from their parent's forms (not in `boxes`)
  /// Of the certified and violated fractions, the parts in undecided leaves' cuts.
  double cut_certified_fraction = 0, cut_violated_fraction = 0;
  std::string stop_reason;            ///< "complete", "max_boxes", "time_limit"
  std::vector<LeafBox> leaves;
  double wall_s = 0;
  int threads = 1;
  int ranks = 1;  ///< MPI ranks that bounded the boxes (verify/mpi_rounds.hpp)
  bool resumed = false;
};

/// Every setting that shapes the result (the state file records these; the
/// budgets, --threads and --state-file / --checkpoint-every are the resuming
/// command line's). The certificate's settings are these and the run's budgets.
nlohmann::json result_settings(const VerifyConfig& config);
/// Takes settings written by result_settings into `config` (the others keep
/// their values); an InputError naming `where` for a value out of range.
void apply_result_settings(const nlohmann::json& settings, VerifyConfig& config, const std::string& where);

/// Verifies the region.
VerifyResult verify(const Model& model, const Region& region, const VerifyConfig& config);
/// Continues the run whose state `config.state_file`... was written to `state_file`.
VerifyResult resume_verify(const Model& model, const std::string& state_file, const VerifyConfig& config);

/// Verifies a single box (the domain box by default).
VerifyResult verify_region(const Model& model, const Box& box, const VerifyConfig& config);

/// The bounds of one box with the chosen bounder; `decided_by` is set to 1 when the
/// affine bounder decides it, 2 when only the interval bounder does, 0 otherwise.
/// `split_score` (if given) receives the splitter's score per coordinate; `pieces`
/// (if asked, and the carried affine bounder runs) the udot pieces of an undecided box.
BoxBounds bound_box(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, Bounder bounder,
                    EvalOptions options, int* decided_by = nullptr, Eigen::VectorXd* split_score = nullptr,
                    UdotPieceRequest pieces = {}, std::optional<LongBoxForms>* forms = nullptr);

}  // namespace asnde
