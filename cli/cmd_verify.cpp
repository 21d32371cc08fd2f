// asnde-audit verify CKPT --out cert.json [--boxes] [--max-boxes N] [--time-limit S]
#include <iostream>

#include "cli/commands.hpp"
#include "models/checkpoint.hpp"
#include "reports/atomic_file.hpp"
#include "reports/cert_json.hpp"
#include "verify/branch_and_bound.hpp"

namespace asnde::cli {

namespace {
struct VerifyArgs {
  std::string checkpoint, out;
  bool boxes = false;
  VerifyConfig config;
};
}  // namespace

void add_verify_command(CLI::App& app) {
  auto a = std::make_shared<VerifyArgs>();
  VerifyConfig& c = a->config;
  CLI::App* sub = app.add_subcommand(
      "verify",
      "Sound branch and bound over the domain box: proves S <= 0 (certified) or lambda_max(S) > 0 (violated)\n"
      "box by box with outward-rounded interval bounds; the rest is undecided. (Bounder: plain interval\n"
      "propagation; tighter bounders are in progress.)");
  sub->add_option("checkpoint", a->checkpoint, "asnde-checkpoint/1 JSON file")->required();
  sub->add_option("--out", a->out, "the certificate JSON (asnde-cert/1) to write")->required();
  sub->add_flag("--boxes", a->boxes, "write every leaf box with its verdict and bounds");
  sub->add_option("--max-boxes", c.max_boxes, "boxes bounded before stopping (default 200000)");
  sub->add_option("--time-limit", c.time_limit, "wall-clock limit in seconds, 0 = none (default 60)");
  sub->add_option("--min-width", c.min_width, "smallest relative box width that is still split (default 1e-6)");
  sub->add_option("--threads", c.threads, "OpenMP threads (default: all); results do not depend on it")
      ->check(CLI::NonNegativeNumber);
  sub->add_flag("--drop-dmdu-udot", c.drop_dMdu_udot, "ablation (iv): leave sum_j dM/du_j udot_j out of Mdot");
  sub->callback([a] {
    const Model model = load_checkpoint(a->checkpoint);
    const VerifyResult res = verify_region(model, model.domain.joint(), a->config);
    write_file_atomic(a->out, cert_json(model, res, a->boxes).dump(1) + "\n");
    std::cerr << cert_summary(model, res) << "  wrote " << a->out << "\n";
  });
}

}  // namespace asnde::cli
