// The bytes a box and its outcome travel as between MPI ranks (verify/box_wire.hpp):
// every outcome of a real run decodes to itself bit for bit (re-encoding gives the
// same bytes, and the fields the run reads are equal), and a short message is an
// InternalError, never a crash.
#include <gtest/gtest.h>

#include <cstring>

#include "models/error.hpp"
#include "verify/box_wire.hpp"
#include "verify/branch_and_bound.hpp"

namespace asnde {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}
bool same_bits(const BoxBounds& a, const BoxBounds& b) {
  return same_bits(a.r_lower, b.r_lower) && same_bits(a.r_upper, b.r_upper) &&
         same_bits(a.metric_eig_min_lower, b.metric_eig_min_lower) &&
         same_bits(a.metric_eig_max_upper, b.metric_eig_max_upper) && same_bits(a.b_u_upper, b.b_u_upper) &&
         same_bits(a.b_w_upper, b.b_w_upper);
}

// Boxes of the trained Duffing model at several depths: undecided ones (kids,
// cuts, udot pieces), decided ones, and infinite parent bounds.
std::vector<BoxTask> tasks_of(const Model& model) {
  const Box dom = model.domain.joint();
  std::vector<BoxTask> tasks;
  for (int depth = 0; depth < 8; ++depth) {
    const double f = 0.5 / (1 << depth);
    for (int corner = 0; corner < 5; ++corner) {
      const Eigen::VectorXd c = dom.lo + (0.1 + 0.2 * corner) * dom.width();
      BoxTask t;
      t.lo = (c - f * dom.width()).cwiseMax(dom.lo);
      t.hi = (c + f * dom.width()).cwiseMin(dom.hi);
      tasks.push_back(t);
    }
  }
  return tasks;
}

TEST(BoxWire, OutcomesOfARealRunDecodeBitForBit) {
  const Model model = load_checkpoint(ASNDE_EXAMPLES_DIR "/trained/duffing-asnde-adaptive.json");
  VerifyConfig cfg;
  const Box dom = model.domain.joint();
  const BoxStepper stepper(model, cfg, dom);
  std::size_t kids = 0, cuts = 0, pieces = 0, leaves = 0;
  for (const BoxTask& t : tasks_of(model)) {
    wire::Writer wt;
    wire::put(wt, t);
    wire::Reader rt(wt.bytes());
    const BoxTask t2 = wire::get_task(rt);
    EXPECT_TRUE(rt.done());
    EXPECT_TRUE(same_bits(t.lo, t2.lo) && same_bits(t.hi, t2.hi) && same_bits(t.parent, t2.parent));

    const BoxOutcome o = stepper.step(t);
    wire::Writer w;
    wire::put(w, o);
    wire::Reader r(w.bytes());
    const BoxOutcome o2 = wire::get_outcome(r);
    EXPECT_TRUE(r.done());
    wire::Writer w2;
    wire::put(w2, o2);
    EXPECT_EQ(w.bytes(), w2.bytes());
    EXPECT_TRUE(same_bits(o.b, o2.b));
    EXPECT_EQ(o.axis, o2.axis);
    EXPECT_EQ(o.decided_by, o2.decided_by);
    EXPECT_EQ(o.sub_boxes, o2.sub_boxes);
    ASSERT_EQ(o.kids.size(), o2.kids.size());
    for (std::size_t i = 0; i < o.kids.size(); ++i) {
      EXPECT_TRUE(same_bits(o.kids[i].lo, o2.kids[i].lo) && same_bits(o.kids[i].hi, o2.kids[i].hi));
      EXPECT_TRUE(same_bits(o.kids[i].bounds, o2.kids[i].bounds));
      EXPECT_EQ(o.kids[i].cut == nullptr, o2.kids[i].cut == nullptr);
    }
    ASSERT_EQ(o.leaf_pieces.size(), o2.leaf_pieces.size());
    for (std::size_t i = 0; i < o.leaf_pieces.size(); ++i) {
      EXPECT_EQ(o.leaf_pieces[i].verdict, o2.leaf_pieces[i].verdict);
      EXPECT_EQ(o.leaf_pieces[i].from_forms, o2.leaf_pieces[i].from_forms);
      EXPECT_TRUE(same_bits(o.leaf_pieces[i].bounds, o2.leaf_pieces[i].bounds));
    }
    ASSERT_EQ(o.cut == nullptr, o2.cut == nullptr);
    if (o.cut) {
      ASSERT_EQ(o.cut->size(), o2.cut->size());
      for (std::size_t i = 0; i < o.cut->size(); ++i) {
        EXPECT_EQ((*o.cut)[i].h, (*o2.cut)[i].h);
        EXPECT_TRUE(same_bits((*o.cut)[i].certified_below, (*o2.cut)[i].certified_below));
      }
    }
    kids += o.kids.size();
    cuts += o.cut ? 1 : 0;
    pieces += o.leaf_pieces.size();
    leaves += box_decided(o.b) ? 1 : 0;
    // Every proper prefix of the message is refused.
    for (std::size_t cut = 0; cut < w.bytes().size(); cut += 1 + w.bytes().size() / 7) {
      wire::Reader shortr(w.bytes().data(), cut);
      EXPECT_THROW(wire::get_outcome(shortr), InternalError);
    }
  }
  // The boxes exercise every part of an outcome.
  EXPECT_GT(kids, 0u);
  EXPECT_GT(cuts, 0u);
  EXPECT_GT(pieces, 0u);
  EXPECT_GT(leaves, 0u);
}

// A round run through a RoundRunner that encodes and decodes every outcome on
// the way (as the MPI ranks do) gives the single process's result.
class WireRunner : public RoundRunner {
 public:
  void begin(const Model&, const VerifyConfig&, const Box&) override { ++runs; }
  int ranks() const override { return 2; }
  void run_round(const BoxStepper& local, const std::vector<BoxTask>& tasks, std::vector<BoxOutcome>& out,
                 std::vector<char>& skipped, int, const RoundHooks&) override {
    // In reverse order, as a far rank might finish them.
    for (std::size_t k = tasks.size(); k-- > 0;) {
      wire::Writer wt;
      wire::put(wt, tasks[k]);
      wire::Reader rt(wt.bytes());
      wire::Writer w;
      wire::put(w, local.step(wire::get_task(rt)));
      wire::Reader r(w.bytes());
      out[k] = wire::get_outcome(r);
      skipped[k] = 0;
    }
  }
  int runs = 0;
};

TEST(BoxWire, ARunThroughTheWireIsTheSingleProcessRun) {
  // The demo in the sanitizers' build (the trained model's 768 boxes took 234 s
  // there; at 256 it had decided nothing).
#ifdef ASNDE_SANITIZED
  const Model model = load_checkpoint(ASNDE_EXAMPLES_DIR "/duffing-demo.json");
  VerifyConfig cfg;
  cfg.max_boxes = 256;
#else
  const Model model = load_checkpoint(ASNDE_EXAMPLES_DIR "/trained/duffing-asnde-adaptive.json");
  VerifyConfig cfg;
  cfg.max_boxes = 768;
#endif
  cfg.time_limit = 0;
  cfg.threads = 1;
  const VerifyResult a = verify(model, box_region(model), cfg);
  WireRunner runner;
  cfg.runner = &runner;
  const VerifyResult b = verify(model, box_region(model), cfg);
  EXPECT_EQ(runner.runs, 1);
  EXPECT_EQ(b.ranks, 2);
  EXPECT_EQ(a.boxes, b.boxes);
  EXPECT_TRUE(same_bits(a.certified_fraction, b.certified_fraction));
  EXPECT_TRUE(same_bits(a.violated_fraction, b.violated_fraction));
  EXPECT_TRUE(same_bits(a.r_upper_bound, b.r_upper_bound));
  ASSERT_EQ(a.leaves.size(), b.leaves.size());
  for (std::size_t i = 0; i < a.leaves.size(); ++i) {
    EXPECT_TRUE(same_bits(a.leaves[i].lo, b.leaves[i].lo) && same_bits(a.leaves[i].hi, b.leaves[i].hi));
    EXPECT_EQ(a.leaves[i].verdict, b.leaves[i].verdict);
  }
  EXPECT_GT(a.certified_fraction, 0);
}

}  // namespace
}  // namespace asnde
