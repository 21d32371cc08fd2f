// Benchmark of the point evaluation (not a test: it prints figures).
//
// For each checkpoint: points per second of the batched evaluation alone and of
// the whole sampled audit of a region (point generation, evaluation, reduction),
// on 1 and 2 threads; the matrix-product FLOPs per point that implies; the same
// machine's rate for Eigen matrix products of exactly the networks' shapes (the
// practical ceiling), measured in the same run; and the ratio of the two.
//
// usage: bench_residual [--points N] CKPT...
#include <omp.h>
#include "asnde/version.hpp"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "models/batched_residual.hpp"
#include "models/checkpoint.hpp"
#include "models/vector_math.hpp"
#include "sampling/point_set.hpp"
#include "sampling/sampler.hpp"
#include "bench/bench_main.hpp"

using namespace asnde;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Eigen products of the networks' shapes for one block, repeated; returns GFLOP/s.
double ceiling_gflops(const Model& model, int threads, double seconds) {
  const auto B = static_cast<Eigen::Index>(BatchedResidual::kBlock);
  struct Shape {
    const Eigen::MatrixXd* W;
    Eigen::Index cols;
  };
  std::vector<Shape> shapes;
  const BatchedResidual br(model);
  // Column counts as the batched path uses them: (1 + tangent directions) B.
  const int field_cols = static_cast<int>(1 + model.n + (model.f.net.reads_u() ? model.m : 0));
  for (const Layer& l : model.f.net.layers) shapes.push_back({&l.weight, field_cols * B});
  if (model.metric.is_network())
    for (const Layer& l : model.metric.net.layers) shapes.push_back({&l.weight, 2 * B});
  double flops_per_rep = 0;
  for (const Shape& s : shapes) flops_per_rep += 2.0 * double(s.W->rows() * s.W->cols() * s.cols);
  double total_flops = 0, wall = 0;
#pragma omp parallel num_threads(threads) reduction(+ : total_flops)
  {
    std::vector<Eigen::MatrixXd> X, P;
    for (const Shape& s : shapes) {
      X.push_back(Eigen::MatrixXd::Random(s.W->cols(), s.cols));
      P.push_back(Eigen::MatrixXd(s.W->rows(), s.cols));
    }
#pragma omp barrier
    const auto t0 = std::chrono::steady_clock::now();
    long reps = 0;
    while (seconds_since(t0) < seconds) {
      for (int r = 0; r < 20; ++r, ++reps)
        for (std::size_t i = 0; i < shapes.size(); ++i) P[i].noalias() = *shapes[i].W * X[i];
    }
    total_flops += double(reps) * flops_per_rep;
#pragma omp barrier
#pragma omp master
    wall = seconds_since(t0);
  }
  return total_flops / wall / 1e9;
}

double batched_points_per_s(const Model& model, int threads, std::size_t count) {
  const BatchedResidual br(model);
  const auto d = static_cast<std::size_t>(model.point_dim());
  const UniformPoints pts(model.domain.joint(), count, 1);
  std::vector<double> z(count * d);
  pts.fill(0, count, z.data());
  std::vector<PointSummary> out(count);
  const std::size_t block = 256;
  const auto blocks = static_cast<long>((count + block - 1) / block);
  const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (long b = 0; b < blocks; ++b) {
    const std::size_t lo = static_cast<std::size_t>(b) * block;
    br.evaluate(&z[lo * d], std::min(block, count - lo), &out[lo]);
  }
  return double(count) / seconds_since(t0);
}

double sample_points_per_s(const Model& model, int threads, std::size_t count) {
  const ResidualEvaluator eval(model);
  const SobolPoints pts(model.domain.joint(), count, true, 1);
  SampleOptions opt;
  opt.threads = threads;
  const auto t0 = std::chrono::steady_clock::now();
  const RegionStats st = sample_region(eval, pts, "interior", 1, opt);
  const double s = seconds_since(t0);
  if (st.count != count) std::abort();
  return double(count) / s;
}

}  // namespace

int run_bench(int argc, char** argv) {
  std::size_t points = 1u << 20;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--points") && i + 1 < argc)
      points = std::stoul(argv[++i]);
    else
      files.push_back(argv[i]);
  }
  if (files.empty()) {
    std::fprintf(stderr, "usage: bench_residual [--points N] CKPT...\n");
    return 2;
  }
  std::printf("asnde-audit %s residual benchmark: %zu points, block %zu, SIMD width %d doubles\n", ASNDE_VERSION,
              points, BatchedResidual::kBlock, vector_math_width());
  for (const std::string& f : files) {
    const Model model = load_checkpoint(f);
    const BatchedResidual br(model);
    const double fpp = br.matmul_flops_per_point();
    std::printf("\n%s: n = %d, m = %d, %.0f matrix-product FLOPs per point\n", model.name.c_str(), model.n,
                model.m, fpp);
    std::printf("  %-8s %16s %16s %12s %14s %18s %8s\n", "threads", "batched pts/s", "sample pts/s", "GFLOP/s",
                "ceiling GF/s", "ceiling pts/s", "ratio");
    for (int t : {1, 2}) {
      const double bp = batched_points_per_s(model, t, points);
      const double sp = sample_points_per_s(model, t, points);
      const double ceil = ceiling_gflops(model, t, 1.0);
      std::printf("  %-8d %16.0f %16.0f %12.1f %14.1f %18.0f %7.1f%%\n", t, bp, sp, sp * fpp / 1e9, ceil,
                  ceil * 1e9 / fpp, 100.0 * sp * fpp / (ceil * 1e9));
    }
  }
  return 0;
}
