#include "verify/box_step.hpp"

#include <omp.h>

#include <atomic>
#include <cmath>
#include <optional>

#include "models/error.hpp"
#include "verify/branch_and_bound.hpp"
#include "verify/residual_bounds.hpp"

namespace asnde {

int split_axis(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, const Box& domain, const Eigen::VectorXd& score,
               double min_width) {
  int best = -1;
  double top = -1;
  for (Eigen::Index k = 0; k < lo.size(); ++k) {
    const double W = domain.hi[k] - domain.lo[k];
    if (!(W > 0)) continue;
    const double w = (hi[k] - lo[k]) / W;
    if (!(w > min_width)) continue;
    const double s = score.size() == lo.size() ? score[k] : w;
    if (s > top) top = s, best = static_cast<int>(k);
  }
  return best;
}

namespace {

// The boxes that replace an undecided box b in the queue: its two halves along
// `axis`, each split again (depth first, up to kDepth levels) while |r| at its
// centre is below kFrac x 4 x the gap its bounds could at best have (the
// parent's gap divided by 4 per level, quadratic convergence), so that bounding
// it could not be expected to decide it. Point evaluations choose which boxes
// are bounded; they never decide a verdict.
void look_ahead_split(const BoxTask& b, int axis, const BoxBounds& bounds, const Eigen::VectorXd& score,
                      const Box& domain, const VerifyConfig& c, const ResidualEvaluator& evaluator,
                      std::vector<BoxOutcome::Kid>& kids) {
  // Measured on the trained Duffing model, 2 threads. With the folded affine
  // bounder (100000 boxes): without look-ahead 30.4% decided in 55 s; depth 1,
  // |r| < gap / 8: 37.1% in 51 s; depth 2: 35.9% in 61 s. With fresh symbols
  // carried (20000 boxes): depth 1, gap / 8: 34.0% in 17.7 s; gap / 4: 36.2% in
  // 15.4 s; gap / 2: 33.2% in 16.7 s; depth 2, gap / 4: 37.0% in 17.1 s, and at
  // 60000 boxes 65.2% in 51 s against depth 1's 63.9% in 52 s.
  constexpr int kDepth = 2;
  constexpr double kFrac = 0.25;  // |r(centre)| < kFrac x (the parent's gap)
  const double gap = bounds.r_upper - bounds.r_lower;
  struct Item {
    BoxTask node;
    int axis, depth;
    double share, gap;
    Eigen::VectorXd score;
  };
  std::vector<Item> stack{{b, axis, 0, 1.0, gap, score}};
  while (!stack.empty()) {
    Item it = std::move(stack.back());
    stack.pop_back();
    const double mid = 0.5 * (it.node.lo[it.axis] + it.node.hi[it.axis]);
    // Right half first on the stack, so the left half is emitted first.
    for (int side = 1; side >= 0; --side) {
      BoxTask half = it.node;
      (side == 0 ? half.hi : half.lo)[it.axis] = mid;
      const double share = 0.5 * it.share;
      const double g = it.gap / 4;
      Eigen::VectorXd sc = it.score;
      if (sc.size() == half.lo.size()) sc[it.axis] *= 0.5;
      int a2 = -1;
      if (c.look_ahead && it.depth < kDepth && std::isfinite(g)) {
        const Eigen::VectorXd cc = 0.5 * (half.lo + half.hi);
        const double r = evaluator.summarize(evaluator.detail(cc.data())).r;
        if (std::isfinite(r) && std::fabs(r) < kFrac * 4 * g) a2 = split_axis(half.lo, half.hi, domain, sc, c.min_width);
      }
      if (a2 >= 0)
        stack.push_back({std::move(half), a2, it.depth + 1, share, g, std::move(sc)});
      else
        kids.push_back({std::move(half.lo), std::move(half.hi), share, bounds, nullptr});
    }
  }
}

}  // namespace

BoxStepper::BoxStepper(const Model& model, const VerifyConfig& config, const Box& domain)
    : model_(model),
      config_(std::make_unique<VerifyConfig>(config)),
      domain_(domain),
      opts_(config.eval_options()),
      evaluator_(model, opts_) {
  // The stepper needs no callbacks; a copy of the caller's would outlive it.
  config_->progress = nullptr;
  config_->runner = nullptr;
}

BoxStepper::~BoxStepper() = default;

// An undecided box's (or udot piece's) cuts, one per udot slice; null if none cuts anything.
std::shared_ptr<const CutSlices> BoxStepper::cuts_of(const LongBoxForms& forms, const Eigen::VectorXd& lo,
                                                     const Eigen::VectorXd& hi, const BoxBounds& b) const {
  CutSlices cuts = forms.slice_cuts(lo, hi, config_->cut_slices, domain_.hi - domain_.lo, b.r_upper, b.r_lower);
  if (cuts.empty()) return nullptr;
  return std::make_shared<const CutSlices>(std::move(cuts));
}

BoxOutcome BoxStepper::step(const BoxTask& b) const {
  BoxOutcome o;
  std::vector<UdotPiece> pieces;
  UdotPieceRequest request;
  if (config_->udot_pieces) request = {&pieces, config_->min_width * (domain_.hi - domain_.lo)};
  std::optional<LongBoxForms> forms;
  // `own`: what this box's own bounding proves; `tight`: that tightened with the
  // bounds it inherited (they hold on it too), which the decisions, the
  // look-ahead and the kids use. A record (o.b, a leaf piece) keeps only what its
  // own box or its forms box proves, since recheck and resume repeat exactly that
  // computation and have no ancestors to inherit from. The inherited part never
  // changes a verdict: an undecided ancestor has r_upper > 0 and r_lower <= 0.
  const BoxBounds own = bound_box(model_, b.lo, b.hi, config_->bounder, opts_, &o.decided_by, &o.score, request,
                                  config_->parent_forms ? &forms : nullptr);
  const BoxBounds tight = tightest(own, b.parent);
  o.b = own;
  if (tight.r_upper > 0 && tight.r_lower <= 0) {
    // A counterexample, proven at one point: the centre as a degenerate box.
    o.centre = 0.5 * (b.lo + b.hi);
    const ResidualEnclosure e = enclose_residual(model_, o.centre, o.centre, opts_);
    o.centre_violates = e.r_lower > 0;
    o.centre_r_lower = e.r_lower;
  }
  if (!box_decided(tight) && !pieces.empty()) {
    // Decided udot pieces are leaves; the undecided ones are split along (x, u)
    // (their udot range was just refined as far as this box's forms allow).
    const Eigen::Index k = model_.n + model_.m + pieces.front().axis;
    const double range = b.hi[k] - b.lo[k];
    for (const UdotPiece& p : pieces) {
      BoxTask piece = b;
      piece.lo[k] = p.lo;
      piece.hi[k] = p.hi;
      const double share = (p.hi - p.lo) / range;
      const BoxBounds pb = tightest(p.bounds, b.parent);
      // Its bounds come from this box's forms over the piece: recorded without
      // the inherited ones, so that recheck can prove them again from the same forms.
      const BoxBounds rec = tightest(p.bounds, own);
      if (box_decided(rec)) {  // (decided(pb) is the same for an undecided parent)
        o.leaf_pieces.push_back({piece.lo, piece.hi, share, rec.r_upper <= 0 ? Verdict::kCertified : Verdict::kViolated,
                                 rec, forms.has_value()});
        continue;
      }
      Eigen::VectorXd sc = o.score;
      if (sc.size() == b.lo.size()) sc[k] = 0;
      const int axis = split_axis(piece.lo, piece.hi, domain_, sc, config_->min_width);
      if (axis < 0) {
        o.leaf_pieces.push_back({piece.lo, piece.hi, share, Verdict::kUndecided, rec, forms.has_value()});
        continue;
      }
      std::vector<BoxOutcome::Kid> kids;
      look_ahead_split(piece, axis, pb, sc, domain_, *config_, evaluator_, kids);
      // The piece's own cut (udot at its vertices): tighter than the box's.
      std::shared_ptr<const CutSlices> piece_cut;
      if (forms && config_->cuts) piece_cut = cuts_of(*forms, piece.lo, piece.hi, pb);
      for (BoxOutcome::Kid& kid : kids) {
        kid.volume_share *= share;
        kid.cut = piece_cut;
        o.kids.push_back(std::move(kid));
      }
    }
  } else if (!box_decided(tight)) {  // also NaN bounds: such a box is split, not kept as a leaf
    o.axis = split_axis(b.lo, b.hi, domain_, o.score, config_->min_width);
    if (o.axis >= 0) look_ahead_split(b, o.axis, tight, o.score, domain_, *config_, evaluator_, o.kids);
  }
  if (forms && !box_decided(tight)) {
    // Parent forms: each kid bounded from this box's forms restricted to it.
    // On the trained Duffing AS-NDE tube (2 threads, 60 s): 7.47% left
    // undecided against 7.86% without; splitting an undecided kid again from
    // the same forms (while their linear part exceeds the nonlinear part, up
    // to 4 or 8 levels) left more undecided at 40000 boxes (9.49%, 9.41%
    // against 8.69%), the budget going to more and smaller queued boxes.
    std::vector<BoxOutcome::Kid> kept;
    // A kid these forms cannot decide (SubBoxLimiter) is queued with the bounds
    // it was given, unless the queue is ordered by the kids' upper bounds
    // (worst), which the restriction tightens.
    std::optional<SubBoxLimiter> limiter;
    if (config_->order != QueueOrder::kWorst) limiter = forms->limiter();
    for (BoxOutcome::Kid& kid : o.kids) {
      if (limiter && !limiter->limits(kid.lo, kid.hi).may_decide) {
        kept.push_back(std::move(kid));
        continue;
      }
      // rec: what these forms prove over the kid, the kid's verdict, record
      // and queue bounds: recheck and resume repeat exactly this computation
      // from the forms box. (Tightening it with the bounds this box inherited
      // decided nothing more, since they are an undecided ancestor's, and left
      // numbers in certificates and state files that nothing could prove again.)
      const BoxBounds rec = tightest(forms->sub_box_bounds(kid.lo, kid.hi, own), own);
      ++o.sub_boxes;
      if (box_decided(rec)) {
        o.leaf_pieces.push_back({std::move(kid.lo), std::move(kid.hi), kid.volume_share,
                                 rec.r_upper <= 0 ? Verdict::kCertified : Verdict::kViolated, rec, true});
        continue;
      }
      kid.bounds = rec;
      kid.from_forms = true;
      kept.push_back(std::move(kid));
    }
    o.kids = std::move(kept);
  }
  if (forms && config_->cuts && !box_decided(tight) && pieces.empty()) o.cut = cuts_of(*forms, b.lo, b.hi, tight);

  return o;
}

std::size_t step_all(const BoxStepper& stepper, const BoxTask* tasks, std::size_t count, BoxOutcome* out,
                     char* skipped, int threads, const RoundHooks& hooks) {
  // A round of slow boxes (a 10-state model's take about a second each) must
  // not overrun the time limit: once it has passed, the boxes not yet started
  // are skipped (the run puts them back in the queue unbounded). Thread 0 also
  // reports progress inside a long round.
  std::atomic<std::size_t> done{0};
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (long i = 0; i < static_cast<long>(count); ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    skipped[k] = 0;
    if (hooks.out_of_time && hooks.out_of_time()) {
      skipped[k] = 1;
      continue;
    }
    if (hooks.progress && omp_get_thread_num() == 0) hooks.progress(done.load());
    out[k] = stepper.step(tasks[k]);
    ++done;
  }
  return done.load();
}

}  // namespace asnde
