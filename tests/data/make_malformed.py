#!/usr/bin/env python3
"""Regenerates tests/data/valid_small.json and the malformed corpus beside it.

Each malformed checkpoint breaks the asnde-checkpoint/1 contract in one way;
EXPECTED.tsv lists, per file, the JSON path the error must name and a phrase its
message must contain. tests/test_checkpoint.cpp and tests/cli_errors.sh check both
and the exit status 2.
"""
import copy
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "malformed")

VALID = {
    "format": "asnde-checkpoint/1",
    "name": "small",
    "state_dim": 2,
    "input_dim": 1,
    "vector_field": {
        "inputs": "xu",
        "input_mean": [0.0, 0.1, 0.0],
        "input_std": [1.0, 2.0, 0.5],
        "prior": {"A": [[0, 1], [-1, -0.4]], "B": [[0], [1]], "c": [0, 0]},
        "layers": [
            {"weight": [[0.1, -0.2, 0.3], [0.0, 0.5, -0.1], [0.2, 0.2, 0.2]], "bias": [0, 0.1, -0.1],
             "activation": "tanh"},
            {"weight": [[0.3, -0.1, 0.05], [0.1, 0.2, -0.3]], "bias": [0, 0], "activation": "identity"},
        ],
        "output_scale": [1.0, 1.0],
        "output_offset": [0.0, 0.0],
    },
    "metric": {
        "kind": "network", "inputs": "xu", "eps": 0.001,
        "layers": [
            {"weight": [[0.2, 0.1, -0.1], [-0.3, 0.2, 0.1]], "bias": [0.1, 0.0], "activation": "softplus"},
            {"weight": [[0.1, 0.2], [0.05, -0.1], [0.2, 0.1]], "bias": [0.5, 0.0, 0.5], "activation": "identity"},
        ],
    },
    "certificate": {"lambda": 0.2},
    "domain": {"x": [[-1.5, 1.5], [-1, 1]], "u": [[-2, 2]], "udot": [[-5, 5]]},
}


def variant(fn):
    d = copy.deepcopy(VALID)
    fn(d)
    return d


CASES = []


def case(name, path, phrase, doc=None, text=None):
    CASES.append((name, path, phrase, doc, text))


def setp(keys, value):
    def f(d):
        o = d
        for k in keys[:-1]:
            o = o[k]
        o[keys[-1]] = value
    return f


def delp(keys):
    def f(d):
        o = d
        for k in keys[:-1]:
            o = o[k]
        del o[keys[-1]]
    return f


case("wrong_format", "/format", "expected \"asnde-checkpoint/1\"", variant(setp(["format"], "asnde-checkpoint/2")))
case("missing_format", "/", "missing required key \"format\"", variant(delp(["format"])))
case("missing_metric", "/", "missing required key \"metric\"", variant(delp(["metric"])))
case("state_dim_zero", "/state_dim", "expected an integer in [1, 64]", variant(setp(["state_dim"], 0)))
case("state_dim_string", "/state_dim", "expected an integer", variant(setp(["state_dim"], "2")))
case("weight_bad_row", "/vector_field/layers/0/weight/1", "expected a row of 3 numbers",
     variant(setp(["vector_field", "layers", 0, "weight", 1], [0.0, 0.5])))
case("weight_wrong_in", "/vector_field/layers/0/weight", "expected 3 columns per row",
     variant(setp(["vector_field", "layers", 0, "weight"], [[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]])))
case("layers_do_not_chain", "/metric/layers/1/weight", "expected 2 columns per row",
     variant(setp(["metric", "layers", 1, "weight"], [[0.1, 0.2, 0.3], [0.05, -0.1, 0], [0.2, 0.1, 0]])))
case("wrong_output_width", "/metric/layers/1/weight", "the last layer has 2 outputs; expected 3",
     variant(setp(["metric", "layers", 1], {"weight": [[0.1, 0.2], [0.05, -0.1]], "bias": [0, 0],
                                            "activation": "identity"})))
case("bias_length", "/vector_field/layers/0/bias", "expected an array of 3 elements",
     variant(setp(["vector_field", "layers", 0, "bias"], [0, 0])))
case("weight_string", "/vector_field/layers/1/weight/0/2", "expected a number, found the string",
     variant(setp(["vector_field", "layers", 1, "weight", 0, 2], "0.05")))
case("unknown_activation", "/vector_field/layers/0/activation", "unknown activation",
     variant(setp(["vector_field", "layers", 0, "activation"], "swish")))
case("std_zero", "/vector_field/input_std/1", "expected a standard deviation > 0",
     variant(setp(["vector_field", "input_std", 1], 0)))
case("std_negative", "/vector_field/input_std/2", "expected a standard deviation > 0",
     variant(setp(["vector_field", "input_std", 2], -1.0)))
case("mean_length", "/vector_field/input_mean", "expected an array of 3 elements",
     variant(setp(["vector_field", "input_mean"], [0, 0])))
case("inputs_bad", "/vector_field/inputs", "expected \"x\" or \"xu\"", variant(setp(["vector_field", "inputs"], "ux")))
case("prior_shape", "/vector_field/prior/A/0", "expected a row of 2 numbers",
     variant(setp(["vector_field", "prior", "A"], [[0, 1, 2], [-1, -0.4, 0]])))
case("metric_kind_unknown", "/metric/kind", "unknown metric kind", variant(setp(["metric", "kind"], "cholesky")))
case("eps_zero", "/metric/eps", "expected eps > 0", variant(setp(["metric", "eps"], 0)))
case("constant_not_spd", "/metric/M", "expected a positive definite matrix",
     variant(setp(["metric"], {"kind": "constant", "M": [[1, 2], [2, 1]]})))
case("constant_not_symmetric", "/metric/M", "expected a symmetric matrix",
     variant(setp(["metric"], {"kind": "constant", "M": [[2, 0.5], [0.4, 1]]})))
case("lambda_negative", "/certificate/lambda", "expected lambda > 0", variant(setp(["certificate", "lambda"], -0.1)))
case("lambda_missing", "/certificate", "missing required key \"lambda\"", variant(setp(["certificate"], {})))
case("domain_lo_gt_hi", "/domain/x/1", "expected lo <= hi", variant(setp(["domain", "x", 1], [1, -1])))
case("domain_wrong_count", "/domain/x", "expected an array of 2 elements",
     variant(setp(["domain", "x"], [[-1.5, 1.5]])))
case("domain_udot_missing", "/domain", "missing required key \"udot\"", variant(delp(["domain", "udot"])))
case("E_rows", "/certificate/E", "expected an array of 2 elements",
     variant(setp(["certificate", "E"], [[1, 0]])))
case("metric_bounds_order", "/metric_bounds", "expected m_lo <= m_hi",
     variant(setp(["metric_bounds"], {"m_lo": 2.0, "m_hi": 1.0})))
case("metric_no_layers", "/metric/layers", "expected at least one layer",
     variant(setp(["metric", "layers"], [])))
# Extensions (issue 23): never ignored. A /1 file holding one is refused; this
# build reads the controller and refuses ONNX in a /1.1 file too.
CONTROLLER = {"inputs": "x", "input_mean": [0, 0], "input_std": [1, 1],
              "layers": [{"weight": [[0.1, 0.2]], "bias": [0], "activation": "identity"}]}
case("v1_with_controller", "/controller", "an asnde-checkpoint/1 file must not hold",
     variant(setp(["controller"], CONTROLLER)))
case("v1_with_onnx", "/vector_field/onnx", "an asnde-checkpoint/1 file must not hold",
     variant(setp(["vector_field", "onnx"], "f.onnx")))
case("v1_with_metric_onnx", "/metric/onnx", "an asnde-checkpoint/1 file must not hold",
     variant(setp(["metric", "onnx"], "m.onnx")))
case("v1_with_relu", "/vector_field/layers/0/activation", "asnde-checkpoint/1.1 extension",
     variant(setp(["vector_field", "layers", 0, "activation"], "relu")))
def v1_softplus_beta(d):
    d["metric"]["layers"][0]["beta"] = 2.0
case("v1_with_softplus_beta", "/metric/layers/0/beta", "asnde-checkpoint/1.1 extension", variant(v1_softplus_beta))
def v11_alpha_on_tanh(d):
    d["format"] = "asnde-checkpoint/1.1"
    d["vector_field"]["layers"][0]["alpha"] = 1.0
case("v11_parameter_of_another_activation", "/vector_field/layers/0/alpha", "is not a parameter of activation",
     variant(v11_alpha_on_tanh))
def v11_leaky_slope(d):
    d["format"] = "asnde-checkpoint/1.1"
    d["vector_field"]["layers"][0]["activation"] = "leaky_relu"
    d["vector_field"]["layers"][0]["negative_slope"] = 1.5
case("v11_leaky_slope_above_1", "/vector_field/layers/0/negative_slope", "expected a negative_slope from 0 to 1",
     variant(v11_leaky_slope))
def v1_dual(d):
    d["metric"]["kind"] = "dual_network"
case("v1_with_dual_metric", "/metric/kind", "asnde-checkpoint/1.1 extension", variant(v1_dual))
def v11_controller_xu(d):
    d["format"] = "asnde-checkpoint/1.1"
    d["controller"] = dict(CONTROLLER, inputs="xu")
case("v11_controller_reads_u", "/controller/inputs", "a controller reads the state only", variant(v11_controller_xu))
def v11_controller_width(d):
    d["format"] = "asnde-checkpoint/1.1"
    d["controller"] = dict(CONTROLLER, layers=[{"weight": [[0.1, 0.2], [0.3, 0.4]], "bias": [0, 0],
                                                "activation": "identity"}])
case("v11_controller_outputs", "/controller/layers/0/weight", "the controller has m = 1 outputs",
     variant(v11_controller_width))
def v11_onnx(path, keep_layers=False, keep_prior=False):
    def f(d):
        d["format"] = "asnde-checkpoint/1.1"
        d["vector_field"]["onnx"] = path
        if not keep_layers:
            del d["vector_field"]["layers"]
        if not keep_prior:
            d["vector_field"].pop("prior", None)
        for key in ["input_mean", "input_std", "output_scale", "output_offset"]:
            d["vector_field"].pop(key, None)
    return f
case("v11_onnx_missing", "/vector_field/onnx", "cannot find the ONNX file", variant(v11_onnx("f.onnx")))
case("v11_onnx_with_layers", "/vector_field/layers", "cannot be given beside",
     variant(v11_onnx("f.onnx", keep_layers=True)))
case("v11_onnx_with_prior", "/vector_field/prior", "cannot be given beside",
     variant(v11_onnx("f.onnx", keep_prior=True)))
case("v11_onnx_directory", "/vector_field/onnx", "is not a regular file", variant(v11_onnx(".")))
case("v11_onnx_garbage", "/vector_field/onnx", "not a valid ONNX model", variant(v11_onnx("not-onnx.onnx")))
case("v11_onnx_input_width", "/vector_field/onnx", "reads [batch, 3]",
     variant(v11_onnx("../onnx/mixed-f.onnx")))
case("v11_onnx_output_width", "/vector_field/onnx", "gives 2 values per sample",
     variant(v11_onnx("../onnx/pendulum-metric.onnx")))

# Raw-text cases: what a JSON writer gets wrong.
good = json.dumps(VALID, indent=1)
case("nan_weight", "/vector_field/layers/0/weight/0/1", "non-finite number NaN",
     text=good.replace("-0.2", "NaN", 1))
case("infinity_bias", "/metric/layers/0/bias/0", "non-finite number Infinity",
     text=json.dumps(variant(setp(["metric", "layers", 0, "bias", 0], 12345.678)), indent=1).replace("12345.678", "Infinity"))
case("truncated", "", "ends early", text=good[: len(good) // 2])
case("empty_file", "", "the file is empty", text="")
case("not_an_object", "/", "expected an object", text="[1, 2, 3]\n")
case("trailing_comma", "/domain", "not valid JSON", text=good.replace('"udot": [\n   [\n    -5,\n    5\n   ]\n  ]', '"udot": [[-5, 5]],'))


def main():
    os.makedirs(OUT, exist_ok=True)
    with open(os.path.join(HERE, "valid_small.json"), "w") as fh:
        json.dump(VALID, fh, indent=1)
        fh.write("\n")
    for f in os.listdir(OUT):
        if f.endswith(".json"):
            os.remove(os.path.join(OUT, f))
    with open(os.path.join(OUT, "EXPECTED.tsv"), "w") as idx:
        idx.write("# file\tjson path the error names (prefix)\tphrase the message contains\n")
        for name, path, phrase, doc, text in CASES:
            with open(os.path.join(OUT, name + ".json"), "w") as fh:
                fh.write(text if text is not None else json.dumps(doc, indent=1) + "\n")
            idx.write(f"{name}.json\t{path}\t{phrase}\n")
    # Bytes that are no protobuf at all, for v11_onnx_garbage.
    with open(os.path.join(OUT, "not-onnx.onnx"), "wb") as fh:
        fh.write(b"\xff\xff\xff\xff not an ONNX model\n")
    print(len(CASES), "malformed checkpoints")


if __name__ == "__main__":
    main()
