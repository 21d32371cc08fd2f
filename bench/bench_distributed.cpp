// What a K-rank run of `mpirun -n K asnde-audit verify` would reach, simulated
// from a real run on this machine (issue 20).
//
// The run (one thread) records, per round, every box's bounding time, the bytes
// its task and its outcome take on the wire (verify/box_wire.hpp), the time rank
// 0 spends encoding and decoding them, and the time between rounds (rank 0
// applying the outcomes, when every other rank waits). A K-rank round is then
// simulated as mpi_rounds.cpp runs it: boxes handed out in batch order to the
// rank that frees first (K ranks of one thread each), each box paying a network
// latency; rank 0's message handling caps the round at N x its cost per box;
// the apply time is serial. Efficiency = the boxes' total time / (K x the
// simulated wall time).
//
// usage: bench_distributed CKPT [--boxes N] [--batch B ...] [--latency-us L]
//                               [--region tube --data CSV [--dilate D]]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <queue>
#include <string>
#include <vector>

#include "bench/bench_main.hpp"
#include "models/checkpoint.hpp"
#include "verify/box_wire.hpp"
#include "verify/branch_and_bound.hpp"
#include "verify/region.hpp"

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Round {
  std::vector<double> cost;  // per box, s
  double wire_s = 0;         // rank 0's encoding and decoding, all boxes
  double apply_s = 0;        // from this round's end to the next round's start
};

// Bounds each round on one thread, timing every box and its trip over the wire.
class TimingRunner : public asnde::RoundRunner {
 public:
  void begin(const asnde::Model&, const asnde::VerifyConfig&, const asnde::Box&) override {}
  int ranks() const override { return 1; }
  void run_round(const asnde::BoxStepper& local, const std::vector<asnde::BoxTask>& tasks,
                 std::vector<asnde::BoxOutcome>& out, std::vector<char>& skipped, int,
                 const asnde::RoundHooks&) override {
    if (!rounds.empty()) rounds.back().apply_s = seconds_since(last_end_);
    Round r;
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      const auto t0 = Clock::now();
      out[i] = local.step(tasks[i]);
      r.cost.push_back(seconds_since(t0));
      skipped[i] = 0;
      const auto t1 = Clock::now();
      asnde::wire::Writer wt, wo;
      asnde::wire::put(wt, tasks[i]);
      asnde::wire::put(wo, out[i]);
      asnde::wire::Reader ro(wo.bytes());
      out[i] = asnde::wire::get_outcome(ro);
      r.wire_s += seconds_since(t1);
      task_bytes += static_cast<double>(wt.bytes().size());
      outcome_bytes += static_cast<double>(wo.bytes().size());
    }
    rounds.push_back(std::move(r));
    last_end_ = Clock::now();
  }
  std::vector<Round> rounds;
  double task_bytes = 0, outcome_bytes = 0;

 private:
  Clock::time_point last_end_;
};

// One round on K ranks: list scheduling in batch order, each box paying `lat`.
double simulate_round(const Round& r, int K, double lat) {
  std::priority_queue<double, std::vector<double>, std::greater<double>> free_at;
  for (int k = 0; k < K; ++k) free_at.push(0.0);
  double end = 0;
  for (double c : r.cost) {
    const double t = free_at.top() + c + (K > 1 ? lat : 0.0);
    free_at.pop();
    free_at.push(t);
    end = std::max(end, t);
  }
  if (K > 1) end = std::max(end, r.wire_s);  // rank 0 handles every box's messages
  return end + r.apply_s;
}

}  // namespace

int run_bench(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: %s CKPT [--boxes N] [--batch B ...] [--latency-us L] [--region tube --data CSV [--dilate D]]\n",
                 argv[0]);
    return 2;
  }
  const std::string ckpt = argv[1];
  std::size_t boxes = 4096;
  std::vector<std::size_t> batches;
  double latency = 20e-6;
  std::string region = "box", data;
  int dilate = 1;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--boxes") boxes = std::strtoull(argv[i + 1], nullptr, 10);
    else if (k == "--batch") batches.push_back(std::strtoull(argv[i + 1], nullptr, 10));
    else if (k == "--latency-us") latency = std::atof(argv[i + 1]) * 1e-6;
    else if (k == "--region") region = argv[i + 1];
    else if (k == "--data") data = argv[i + 1];
    else if (k == "--dilate") dilate = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "%s: unknown option %s\n", argv[0], k.c_str());
      return 2;
    }
  }
  if (batches.empty()) batches = {256, 4096};
  const asnde::Model model = asnde::load_checkpoint(ckpt);
  const asnde::Region reg =
      region == "tube" ? asnde::tube_region_from_csv(model, data, 16, dilate) : asnde::box_region(model);
  std::printf("%s (n = %d, m = %d), %s region, %zu boxes per run, one thread, latency %.0f us per box\n",
              model.name.c_str(), model.n, model.m, region.c_str(), boxes, latency * 1e6);
  for (std::size_t batch : batches) {
    asnde::VerifyConfig cfg;
    cfg.max_boxes = boxes;
    cfg.time_limit = 0;
    cfg.threads = 1;
    cfg.batch = batch;
    TimingRunner runner;
    cfg.runner = &runner;
    const auto t0 = Clock::now();
    const asnde::VerifyResult res = asnde::verify(model, reg, cfg);
    const double wall = seconds_since(t0);
    double work = 0, wire = 0, apply = 0;
    std::size_t n = 0;
    for (const Round& r : runner.rounds) {
      for (double c : r.cost) work += c;
      wire += r.wire_s;
      apply += r.apply_s;
      n += r.cost.size();
    }
    std::printf("\nbatch %zu: %zu rounds, %zu boxes, %.2f s (%.1f boxes/s); decided %.3f%%\n", batch,
                runner.rounds.size(), n, wall, n / wall, 100 * (res.certified_fraction + res.violated_fraction));
    std::printf("  per box: bounding %.3f ms, rank 0's wire work %.1f us, traffic %.0f B out + %.0f B back; "
                "between rounds %.2f ms per round\n",
                1e3 * work / n, 1e6 * wire / n, runner.task_bytes / n, runner.outcome_bytes / n,
                1e3 * apply / runner.rounds.size());
    std::printf("  ranks  simulated wall  efficiency\n");
    for (int K : {1, 2, 16, 64, 256, 1024}) {
      double t = 0;
      for (const Round& r : runner.rounds) t += simulate_round(r, K, latency);
      std::printf("  %5d  %12.3f s  %9.1f%%\n", K, t, 100 * work / (K * t));
    }
  }
  return 0;
}
