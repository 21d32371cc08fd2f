"""Export PyTorch models to the asnde-checkpoint/1 contract.

The interface for every PyTorch user of asnde-audit. A vector field and a metric
network are `nn.Sequential` stacks of `nn.Linear` and activation modules
(`nn.Tanh`, `nn.Sigmoid`, `nn.Softplus` with beta 1, `nn.Identity`); input
standardization and output scale / offset are given as tensors (the network then
reads (v - mean) / std and its value is offset + scale * raw, as the contract says).

    from asnde_export import export_checkpoint
    export_checkpoint("model.json", name="duffing/as-nde",
                      state_dim=2, input_dim=1,
                      vector_field=f_net, field_inputs="xu", field_mean=mu, field_std=sd,
                      metric=m_net, metric_kind="network", metric_inputs="xu", metric_eps=1e-3,
                      lam=0.1, domain={"x": [[-2, 2], [-2, 2]], "u": [[-1, 1]], "udot": [[-3, 3]]})

`metric` may also be "identity" or a constant SPD tensor (kind constant). Values are
written as float64 with `allow_nan=False`, so a diverged model fails here, not in
the audit.
"""
import json
import math

import torch
from torch import nn

_ACTIVATIONS = {nn.Tanh: "tanh", nn.Sigmoid: "sigmoid", nn.Identity: "identity"}


class ExportError(ValueError):
    pass


def _floats(t):
    t = torch.as_tensor(t).detach().to(torch.float64).cpu()
    if not torch.isfinite(t).all():
        raise ExportError("non-finite value in a tensor being exported")
    return t.tolist()


def network_layers(seq):
    """The `layers` list of a Network from an nn.Sequential (or a single nn.Linear)."""
    modules = [seq] if isinstance(seq, nn.Linear) else list(seq)
    layers = []
    for mod in modules:
        if isinstance(mod, nn.Linear):
            bias = mod.bias if mod.bias is not None else torch.zeros(mod.out_features)
            layers.append({"weight": _floats(mod.weight), "bias": _floats(bias), "activation": "identity"})
            continue
        if not layers:
            raise ExportError(f"activation {type(mod).__name__} before the first nn.Linear")
        if isinstance(mod, nn.Softplus):
            if mod.beta != 1:
                raise ExportError("nn.Softplus with beta != 1 is not in the contract")
            name = "softplus"
        else:
            name = next((v for k, v in _ACTIVATIONS.items() if isinstance(mod, k)), None)
            if name is None:
                raise ExportError(f"unsupported module {type(mod).__name__}: use Linear, Tanh, Sigmoid, Softplus, Identity")
        if layers[-1]["activation"] != "identity" and name != "identity":
            raise ExportError("two activations in a row")
        if name != "identity":
            layers[-1]["activation"] = name
    return layers


def network_spec(seq, inputs, mean=None, std=None, scale=None, offset=None):
    spec = {"inputs": inputs, "layers": network_layers(seq)}
    if mean is not None:
        spec["input_mean"] = _floats(mean)
    if std is not None:
        spec["input_std"] = _floats(std)
    if scale is not None:
        spec["output_scale"] = _floats(scale)
    if offset is not None:
        spec["output_offset"] = _floats(offset)
    return spec


def export_checkpoint(path, *, name, state_dim, input_dim, vector_field, lam, domain,
                      field_inputs="xu", field_mean=None, field_std=None, field_scale=None, field_offset=None,
                      prior=None, metric="identity", metric_kind="network", metric_inputs="xu", metric_eps=1e-3,
                      metric_mean=None, metric_std=None, metric_scale=None, metric_offset=None,
                      E=None, metric_bounds=None, extra=None):
    """Writes the checkpoint to `path` and returns the document."""
    vf = network_spec(vector_field, field_inputs, field_mean, field_std, field_scale, field_offset) \
        if vector_field is not None else {"layers": []}
    if prior:
        vf["prior"] = {k: _floats(v) for k, v in prior.items()}
    if isinstance(metric, str):
        if metric != "identity":
            raise ExportError("metric must be 'identity', a constant SPD tensor or an nn.Sequential")
        met = {"kind": "identity"}
    elif isinstance(metric, torch.Tensor):
        M = metric.detach().to(torch.float64)
        met = {"kind": "constant", "M": _floats(0.5 * (M + M.T))}
    else:
        met = network_spec(metric, metric_inputs, metric_mean, metric_std, metric_scale, metric_offset)
        met.update({"kind": metric_kind, "eps": float(metric_eps)})
    cert = {"lambda": float(lam)}
    if E is not None:
        cert["E"] = _floats(E)
    doc = {"format": "asnde-checkpoint/1", "name": name, "state_dim": int(state_dim), "input_dim": int(input_dim),
           "vector_field": vf, "metric": met, "certificate": cert, "domain": domain}
    if metric_bounds:
        doc["metric_bounds"] = metric_bounds
    if extra:
        doc.update(extra)
    if not (lam > 0 and math.isfinite(lam)):
        raise ExportError("lambda must be a finite number > 0")
    with open(path, "w") as fh:
        json.dump(doc, fh, allow_nan=False)
        fh.write("\n")
    return doc
