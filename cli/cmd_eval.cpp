// asnde-audit eval CKPT --points P.csv --out V.csv [--json]
#include <algorithm>
#include <iostream>
#include <new>
#include <vector>

#include "cli/commands.hpp"
#include "models/checkpoint.hpp"
#include "models/residual.hpp"
#include "reports/atomic_file.hpp"
#include "reports/point_output.hpp"
#include "sampling/csv.hpp"
#include "sampling/sampler.hpp"

namespace asnde::cli {

namespace {
struct EvalArgs {
  std::string checkpoint, points, out;
  bool json = false;
  bool drop = false;
  int threads = 0;
};
}  // namespace

void add_eval_command(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* sub = app.add_subcommand("eval", "Evaluate the residual and its figures at given points.");
  sub->add_option("checkpoint", args->checkpoint, "asnde-checkpoint/1 JSON file")->required();
  sub->add_option("--points", args->points,
                  "CSV with a header naming x1..xn, u1..um and optionally udot1..udotm (absent: 0)")
      ->required();
  sub->add_option("--out", args->out,
                  "output file: the point columns, then r, metric_eig_min, metric_eig_max, metric_cond, b_u, b_w, "
                  "rate (%.17g)")
      ->required();
  sub->add_flag("--json", args->json, "write --out as JSON (asnde-eval/1) with f, A, B, M, Mdot and S as well");
  sub->add_flag("--drop-dmdu-udot", args->drop,
                "ablation (iv): leave sum_j dM/du_j udot_j out of Mdot");
  sub->add_option("--threads", args->threads, "OpenMP threads (default: all); results do not depend on it")
      ->check(kThreads);
  sub->callback([args] {
    refuse_output_over_inputs(args->out, {args->checkpoint, args->points});
    const Model model = load_checkpoint(args->checkpoint);
    const PointTable table = read_points_csv(args->points, model.n, model.m);
    const EvalOptions options{args->drop, {}};
    const ResidualEvaluator eval(model, options);
    const auto count = static_cast<long>(table.z.rows());
    // Row-major copy so that point i is contiguous.
    const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> z = table.z;
    // The CSV output is made in chunks of rows, so that only a chunk's details
    // (about 2.4 KB a row) are held at once; the JSON document holds them all.
    // An allocation that fails inside the parallel loop is carried out of it
    // (an exception may not leave an OpenMP region) and reported as bad input.
    const long chunk = args->json ? std::max<long>(count, 1) : 4096;
    std::string csv = args->json ? std::string() : points_csv_header(model);
    std::vector<PointDetail> details;
    std::vector<PointSummary> summaries;
    for (long first = 0; first < count; first += chunk) {
      const long rows = std::min(chunk, count - first);
      details.assign(static_cast<std::size_t>(rows), PointDetail{});
      summaries.assign(static_cast<std::size_t>(rows), PointSummary{});
      bool out_of_memory = false;
#pragma omp parallel for schedule(dynamic, 64) num_threads(resolve_threads(args->threads))
      for (long i = 0; i < rows; ++i) {
        try {
          details[static_cast<std::size_t>(i)] = eval.detail(z.row(first + i).data());
          summaries[static_cast<std::size_t>(i)] = eval.summarize(details[static_cast<std::size_t>(i)]);
        } catch (const std::bad_alloc&) {
#pragma omp atomic write
          out_of_memory = true;
        }
      }
      if (out_of_memory) throw std::bad_alloc();
      if (!args->json) csv += points_csv_rows(details, summaries);
    }
    if (args->json)
      write_file_atomic(args->out, points_json(model, options, details, summaries).dump(1) + "\n");
    else
      write_file_atomic(args->out, csv);
    std::cerr << "evaluated " << count << " points of " << model.name << " -> " << args->out << "\n";
  });
}

}  // namespace asnde::cli
