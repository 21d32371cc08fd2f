// asnde-audit merge S0.json S1.json ... --out cert.json [--checkpoint CKPT] [--data DATA]
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "cli/commands.hpp"
#include "models/checkpoint.hpp"
#include "models/error.hpp"
#include "models/json_source.hpp"
#include "reports/atomic_file.hpp"
#include "verify/merge.hpp"

namespace asnde::cli {

namespace {
struct MergeArgs {
  std::vector<std::string> shards;
  std::string out, checkpoint;
  MergeOptions options;
};
}  // namespace

void add_merge_command(CLI::App& app) {
  auto a = std::make_shared<MergeArgs>();
  CLI::App* sub = app.add_subcommand(
      "merge",
      "Joins the certificates of a region's shards (verify --shard I/N --boxes) into the certificate of the\n"
      "whole region. Trusts none of them: checks that they come from the same checkpoint (SHA-256), region,\n"
      "shard count and settings, that their cells are the region's units each once, and proves every leaf\n"
      "again (recheck of the joined certificate); writes nothing unless all of it is confirmed.\n"
      "Exit status 0 when confirmed, 1 when a leaf or figure is not, 2 on certificates that do not fit.");
  sub->add_option("shards", a->shards, "the shards' asnde-cert/1 files, in any order")->required();
  sub->add_option("--out", a->out, "the joined certificate to write")->required();
  sub->add_option("--checkpoint", a->checkpoint,
                  "the checkpoint (default: the path the first certificate names; its SHA-256 must match)");
  sub->add_option("--data", a->options.data_file,
                  "a tube's data file (default: the path the certificates name)");
  sub->callback([a] {
    std::vector<std::string> inputs = a->shards;
    std::string ckpt = a->checkpoint;
    if (ckpt.empty()) {
      const nlohmann::json first = parse_json_file(a->shards.front());
      const JsonNode root(first, "", a->shards.front());
      root.expect_object();
      ckpt = root.at("checkpoint").at("path").string();
    }
    refuse_output_over_inputs(a->out, {ckpt, a->options.data_file});
    for (const std::string& f : inputs) refuse_output_over_inputs(a->out, {f});
    const Model model = load_checkpoint(ckpt);
    // The joined certificate is rechecked from a scratch file of its own.
    std::string scratch = (std::filesystem::temp_directory_path() / "asnde-merge-XXXXXX").string();
    const int fd = ::mkstemp(scratch.data());
    if (fd < 0) throw InputError(scratch, "", "cannot create a scratch file", "check TMPDIR");
    ::close(fd);
    struct Remove {
      std::string path;
      ~Remove() { std::remove(path.c_str()); }
    } remove_scratch{scratch};
    a->options.scratch_file = scratch;
    const MergeResult r = merge_shards(model, a->shards, a->options);
    write_file_atomic(a->out, r.certificate.dump(1) + "\n");
    std::cerr << "merged " << r.shards << " shards (" << r.join_s << " s), rechecked (" << r.recheck_s << " s): "
              << r.recheck.boxes << " leaves confirmed; certified "
              << 100 * r.certificate.at("certified_fraction").get<double>() << "%, violated "
              << 100 * r.certificate.at("violated_fraction").get<double>() << "%, undecided "
              << 100 * r.certificate.at("undecided_fraction").get<double>() << "% of the region\n  wrote " << a->out
              << "\n";
  });
}

}  // namespace asnde::cli
