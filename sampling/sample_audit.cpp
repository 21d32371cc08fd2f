#include "sampling/sample_audit.hpp"

#include <chrono>
#include <fstream>
#include <memory>
#include <sstream>

#include "models/error.hpp"
#include "models/sha256.hpp"
#include "sampling/csv.hpp"
#include "sampling/point_set.hpp"

namespace asnde {

const char* SampleAuditConfig::method_name(Method m) {
  switch (m) {
    case Method::kSobol: return "sobol";
    case Method::kGrid: return "grid";
    case Method::kUniform: return "uniform";
  }
  return "?";
}

SampleAudit run_sample_audit(const Model& model, const SampleAuditConfig& config,
                             const std::function<void(const std::string&, std::size_t, std::size_t)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  const ResidualEvaluator eval(model, EvalOptions{config.drop_dMdu_udot, {}});
  const Box box = model.domain.joint();
  SampleAudit audit;
  audit.config = config;

  auto run = [&](const std::string& region, const PointSet& points) {
    SampleOptions opt;
    opt.threads = config.threads;
    opt.spread = config.spread;
    if (progress) opt.progress = [&](std::size_t done, std::size_t total) { progress(region, done, total); };
    audit.regions.push_back(sample_region(eval, points, region, config.seed, opt));
  };

  std::unique_ptr<PointSet> interior;
  switch (config.method) {
    case SampleAuditConfig::Method::kGrid:
      interior = std::make_unique<GridPoints>(box, config.grid_per_axis);
      break;
    case SampleAuditConfig::Method::kSobol:
      interior = std::make_unique<SobolPoints>(box, config.count, true, config.seed);
      break;
    case SampleAuditConfig::Method::kUniform:
      interior = std::make_unique<UniformPoints>(box, config.count, config.seed);
      break;
  }
  run("interior", *interior);
  const std::size_t n_default = interior->size();

  if (config.shell_delta > 0) {
    const ShellPoints shell(box, config.shell_count ? config.shell_count : n_default, config.shell_delta, config.seed);
    run("shell", shell);
  }
  if (!config.hull_csv.empty()) {
    const PointTable data = read_points_csv(config.hull_csv, model.n, model.m);
    std::ifstream in(config.hull_csv, std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    audit.hull_sha256 = sha256_hex(bytes.str());
    const int xu = model.n + model.m;
    Eigen::MatrixXd observed = data.has_udot ? data.z : Eigen::MatrixXd(data.z.leftCols(xu));
    const HullPoints hull(std::move(observed), data.has_udot, model.domain.udot,
                          config.hull_count ? config.hull_count : n_default, config.seed, config.hull_csv);
    run("hull", hull);
  }
  audit.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return audit;
}

}  // namespace asnde
