"""Fine-tune a trained BNN or ensemble on multi-step windows of its data (``models.bnn.finetune_multistep``).

    python experiments/hand/multistep_finetune.py --model runs/hand2m4/bnn --data data/hand_2m4 \\
        --horizon 16 --out runs/hand2m4/bnn_ms16

The deterministic multi-step mean of the hand's BNN drifts 2-15 mm from true executions by 100 steps
(docs/hand.md, "The belief against the true hand"); this trains the network against that drift on
windows of ``--horizon`` steps of the training episodes, keeping the one-step NLL. Writes
``<out>/model.msgpack`` (the checkpoint's header records the source checkpoint and the fine-tune's
report) and ``<out>/report.json``; compare with ``experiments/hand/belief_spread.py --models <src> <out>``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    import jax

    from beliefjax import data, models
    from beliefjax.io import jsonable, write_json
    from beliefjax.models.bnn import finetune_multistep

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", required=True, help="a BNN or ensemble checkpoint, or its run folder")
    ap.add_argument("--data", required=True, help="the dataset it was trained on")
    ap.add_argument("--horizon", type=int, default=16)
    ap.add_argument("--weight", type=float, default=1.0, help="of the multi-step error against the one-step NLL")
    ap.add_argument("--windows", type=int, default=200_000)
    ap.add_argument("--epochs", type=int, default=4)
    ap.add_argument("--steps-per-epoch", type=int, default=500)
    ap.add_argument("--batch-size", type=int, default=256)
    ap.add_argument("--learning-rate", type=float, default=3e-4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    src = Path(args.model) / "model.msgpack" if Path(args.model).is_dir() else Path(args.model)
    if not src.is_file():
        print(f"error: --model {args.model}: no checkpoint file there", file=sys.stderr)
        return 2
    header = models.read_header(src)
    if header.get("model_type") not in ("bnn", "ensemble"):
        print(f"error: --model {src} is a {header.get('model_type')!r} checkpoint, not a BNN or an ensemble",
              file=sys.stderr)
        return 2
    model, params = models.load(src, ("bnn", "ensemble"))
    env = header.get("dataset_env") or "hand"
    batch = data.load(args.data, env=env)
    t0 = time.monotonic()
    tuned, rep = finetune_multistep(
        model, params, batch, horizon=args.horizon, weight=args.weight, windows=args.windows,
        train=dict(max_epochs=args.epochs, steps_per_epoch=args.steps_per_epoch, batch_size=args.batch_size,
                   learning_rate=args.learning_rate, patience=2),
        key=jax.random.key(args.seed), progress=not args.no_progress)
    rep.update(source=str(src), data=str(args.data), seconds=round(time.monotonic() - t0, 1))
    out = Path(args.out)
    models.save(out / "model.msgpack", model, tuned, config=dict(header.get("config") or {}, multistep=vars(args)),
                dataset=header.get("dataset_manifest_id"), dataset_env=header.get("dataset_env"),
                extra=dict(multistep=jsonable({k: v for k, v in rep.items() if k != "history"})))
    write_json(out / "report.json", jsonable(rep))
    print(f"fine-tuned {src} on {rep['windows']:,} windows of {args.horizon} steps in {rep['seconds']} s; "
          f"validation final-step RMS per state coordinate {[round(v, 3) for v in rep['val_final_rms_before']]} -> "
          f"{[round(v, 3) for v in rep['val_final_rms_after']]}; wrote {out / 'model.msgpack'}")
    print(json.dumps(dict(best_epoch=rep["history"]["best_epoch"], val_loss=rep["history"]["val_loss"])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
