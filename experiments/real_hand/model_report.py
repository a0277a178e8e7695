"""Held-out one-step report of models trained on a real T42's recordings (docs/real_hand.md).

    python experiments/real_hand/model_report.py --data data/t42/held_h2 \\
        --models runs/t42/h2/gp runs/t42/h2/bnn runs/t42/h2/ensemble --classifier runs/t42/h2/classifier \\
        --json docs/real_hand_models_h2.json

``--data``: the held-out test paths imported as transitions (paths the models never saw). Transition
models: RMSE, Gaussian NLL and the fraction of next states inside the predicted 1- and 2-sigma intervals
per output (x, y in mm; load 1, load 2 in raw units; nominal 68.3 / 95.4 %), on the transitions that did
not end in a failure (a drop's next state is not the dynamics the models learn), by
``beliefjax.models.metrics.gaussian_report``, as ``beliefjax.train`` reports. The classifier: AUC and Brier
score of p_fail on every held-out transition.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from beliefjax import data
from beliefjax.models import load as load_model
from beliefjax.models.metrics import classifier_report, gaussian_report
from beliefjax.train import predict_rows

DIMS = ("x", "y", "load1", "load2")


def report(data_dir: str, model_dirs: list[str], classifier_dir: str | None) -> dict:
    held = data.load(data_dir, env="t42")
    x, u, y, failed = (np.asarray(a) for a in (held.x, held.u, held.x_next, held.failed))
    ok = ~failed
    out: dict = dict(data=data_dir, rows=int(len(x)), rows_not_failed=int(ok.sum()), models={})
    for d in model_dirs:
        model, params = load_model(Path(d) / "model.msgpack")
        mean, var = predict_rows(model, params, x[ok], u[ok])
        g = gaussian_report(y[ok], mean, var)
        out["models"][str(d)] = dict(
            n=g["n"], nll=g["nll"], within_1sigma=g["within_1sigma"], within_2sigma=g["within_2sigma"],
            per_dim={k: dict(zip(DIMS, g["per_dim"][k])) for k in ("rmse", "nll", "within_1sigma", "within_2sigma")})
    if classifier_dir:
        model, params = load_model(Path(classifier_dir) / "model.msgpack")
        f = jax.jit(jax.vmap(model.p_success, in_axes=(None, 0, 0)))
        p_fail = 1.0 - np.asarray(f(params, jnp.asarray(x), jnp.asarray(u)))
        out["classifier"] = dict(path=str(classifier_dir), **classifier_report(failed, p_fail))
    return out


def print_report(rep: dict) -> None:
    print(f"held-out: {rep['data']} ({rep['rows']} transitions, {rep['rows_not_failed']} not failed)")
    print(f"  {'model':<24} {'NLL':>7}  " + "  ".join(f"{d + ' 1s/2s %':>15}" for d in DIMS) + "  rmse x, y (mm)")
    for name, r in rep["models"].items():
        pd = r["per_dim"]
        cells = "  ".join(f"{100 * pd['within_1sigma'][d]:6.1f} /{100 * pd['within_2sigma'][d]:6.1f}" for d in DIMS)
        print(f"  {name:<24} {r['nll']:7.3f}  {cells}  {pd['rmse']['x']:.3f}, {pd['rmse']['y']:.3f}")
    if "classifier" in rep:
        c = rep["classifier"]
        print(f"  classifier: AUC {c['auc']:.3f}, Brier {c['brier']:.5f} (constant {c['brier_constant']:.5f}), "
              f"failures {int(round(c['failure_rate'] * c['n']))} of {c['n']}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="held-out transitions (python -m beliefjax.importer importing=t42)")
    ap.add_argument("--models", nargs="*", default=[])
    ap.add_argument("--classifier", default=None)
    ap.add_argument("--json", default=None, help="also write the report here")
    args = ap.parse_args(argv)
    rep = report(args.data, args.models, args.classifier)
    print_report(rep)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rep, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
