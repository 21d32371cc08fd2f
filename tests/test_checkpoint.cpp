// The loader: a valid checkpoint reads as the contract says, and every malformed
// checkpoint of the corpus gets its own message naming the JSON path.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "models/checkpoint.hpp"
#include "models/json_source.hpp"
#include "models/residual.hpp"
#include "models/sha256.hpp"

namespace asnde {
namespace {

const std::string kData = ASNDE_TEST_DATA_DIR;

TEST(Checkpoint, ValidSmallLoads) {
  const Model m = load_checkpoint(kData + "/valid_small.json");
  EXPECT_EQ(m.name, "small");
  EXPECT_EQ(m.n, 2);
  EXPECT_EQ(m.m, 1);
  EXPECT_EQ(m.f.net.layers.size(), 2u);
  EXPECT_EQ(m.f.net.layers[0].activation, Activation::kTanh);
  EXPECT_EQ(m.metric.kind, MetricKind::kNetwork);
  EXPECT_DOUBLE_EQ(m.metric.eps, 0.001);
  EXPECT_DOUBLE_EQ(m.lambda, 0.2);
  EXPECT_EQ(m.E, Eigen::MatrixXd::Identity(2, 2));
  EXPECT_DOUBLE_EQ(m.domain.udot.hi[0], 5);
  EXPECT_DOUBLE_EQ(m.f.net.layers[0].weight(0, 1), -0.2);  // row-major, out x in
  EXPECT_EQ(m.sha256.size(), 64u);
}

// The lower triangle in torch.tril_indices order, softplus(.) + eps on the diagonal,
// M = L L^T + eps I: checked on a network whose output is its offset alone.
TEST(Checkpoint, TrilOrderSoftplusDiagonalAndEps) {
  const char* text = R"({
    "format": "asnde-checkpoint/1", "state_dim": 3, "input_dim": 0,
    "vector_field": {"layers": [], "prior": {"A": [[-1,0,0],[0,-1,0],[0,0,-1]]}},
    "metric": {"kind": "network", "inputs": "x", "eps": 0.01,
               "layers": [{"weight": [[0,0,0],[0,0,0],[0,0,0],[0,0,0],[0,0,0],[0,0,0]],
                           "bias": [0.5, 1, -0.3, 2, 3, 0.7], "activation": "identity"}]},
    "certificate": {"lambda": 0.1},
    "domain": {"x": [[-1,1],[-1,1],[-1,1]]}
  })";
  const Model m = parse_checkpoint(parse_json_text(text, "inline"), "inline");
  auto sp = [](double v) { return std::log1p(std::exp(v)); };
  Eigen::Matrix3d L = Eigen::Matrix3d::Zero();
  // (0,0) (1,0) (1,1) (2,0) (2,1) (2,2)
  L(0, 0) = sp(0.5) + 0.01;
  L(1, 0) = 1;
  L(1, 1) = sp(-0.3) + 0.01;
  L(2, 0) = 2;
  L(2, 1) = 3;
  L(2, 2) = sp(0.7) + 0.01;
  const Eigen::Matrix3d expected = L * L.transpose() + 0.01 * Eigen::Matrix3d::Identity();
  const Eigen::MatrixXd M = m.metric.value<double>(Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::VectorXd(0));
  EXPECT_LT((M - expected).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(Checkpoint, NetworkFullIsRowMajorReshape) {
  const char* text = R"({
    "format": "asnde-checkpoint/1", "state_dim": 2, "input_dim": 1,
    "vector_field": {"layers": [], "prior": {"A": [[-1,0],[0,-1]], "B": [[1],[0]]}},
    "metric": {"kind": "network_full", "inputs": "xu", "eps": 0.001,
               "layers": [{"weight": [[0,0,0],[0,0,0],[0,0,0],[0,0,0]],
                           "bias": [1, 2, 3, 4], "activation": "identity"}]},
    "certificate": {"lambda": 0.1, "E": [[1], [0.5]]},
    "domain": {"x": [[-1,1],[-1,1]], "u": [[0, 1]], "udot": [[-1, 1]]}
  })";
  const Model m = parse_checkpoint(parse_json_text(text, "inline"), "inline");
  Eigen::Matrix2d F;
  F << 1, 2, 3, 4;
  const Eigen::Matrix2d expected = F * F.transpose() + 0.001 * Eigen::Matrix2d::Identity();
  const Eigen::MatrixXd M = m.metric.value<double>(Eigen::Vector2d(0, 0), Eigen::VectorXd::Zero(1));
  EXPECT_LT((M - expected).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_EQ(m.E.cols(), 1);
}

TEST(Checkpoint, AutonomousModelNeedsNoInputDomain) {
  const char* text = R"({
    "format": "asnde-checkpoint/1", "state_dim": 1, "input_dim": 0,
    "vector_field": {"layers": [], "prior": {"A": [[-2]], "B": []}},
    "metric": {"kind": "identity"},
    "certificate": {"lambda": 0.5},
    "domain": {"x": [[-1, 1]], "u": [], "udot": []}
  })";
  const Model m = parse_checkpoint(parse_json_text(text, "inline"), "inline");
  EXPECT_EQ(m.m, 0);
  const ResidualEvaluator eval(m);
  const double z[1] = {0.3};
  const PointSummary s = eval.summarize(eval.detail(z));
  EXPECT_DOUBLE_EQ(s.r, -4 + 1.0);  // 2 A + 2 lambda
  EXPECT_DOUBLE_EQ(s.b_u, 0);
}

struct Malformed {
  std::string file, path, phrase;
};

std::vector<Malformed> corpus() {
  std::ifstream in(kData + "/malformed/EXPECTED.tsv");
  std::vector<Malformed> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    Malformed m;
    std::getline(ss, m.file, '\t');
    std::getline(ss, m.path, '\t');
    std::getline(ss, m.phrase, '\t');
    out.push_back(m);
  }
  return out;
}

TEST(Checkpoint, CorpusHasAtLeastTwentyCases) { EXPECT_GE(corpus().size(), 20u); }

TEST(Checkpoint, EveryMalformedCheckpointNamesItsPathAndProblem) {
  for (const Malformed& c : corpus()) {
    const std::string file = kData + "/malformed/" + c.file;
    try {
      load_checkpoint(file);
      ADD_FAILURE() << c.file << " loaded without error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), file);
      EXPECT_EQ(e.where().rfind(c.path, 0), 0u) << c.file << ": error at '" << e.where() << "', expected '" << c.path
                                                << "'\n" << e.what();
      EXPECT_NE(std::string(e.what()).find(c.phrase), std::string::npos)
          << c.file << ": message lacks '" << c.phrase << "':\n" << e.what();
      EXPECT_FALSE(e.fix().empty() && e.problem().empty()) << c.file;
    }
  }
}

// A file marked asnde-checkpoint/1.1 that uses no extension is the /1 model.
TEST(Checkpoint, VersionOnePointOneWithoutExtensionsIsTheSameModel) {
  std::ifstream in(kData + "/valid_small.json");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const Model a = parse_checkpoint(parse_json_text(text, "v1"), "v1");
  const std::string from = "\"asnde-checkpoint/1\"";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "\"asnde-checkpoint/1.1\"");
  const Model b = parse_checkpoint(parse_json_text(text, "v11"), "v11");
  EXPECT_EQ(a.n, b.n);
  EXPECT_EQ(a.m, b.m);
  EXPECT_EQ(a.f.net.layers.size(), b.f.net.layers.size());
  EXPECT_EQ(a.f.net.layers[0].weight, b.f.net.layers[0].weight);
  EXPECT_EQ(a.lambda, b.lambda);
}

TEST(Checkpoint, MissingFileIsAnInputError) {
  EXPECT_THROW(load_checkpoint(kData + "/does-not-exist.json"), InputError);
}

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

}  // namespace
}  // namespace asnde
