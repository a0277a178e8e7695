"""Figure of a point2d dataset sample: positions coloured by failure, corridors visible.

    python experiments/plot_dataset.py data/point2d docs/point2d_dataset.png
"""

import argparse

from beliefjax import data, make
from beliefjax.viz import plot_point2d_dataset


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("dataset")
    ap.add_argument("out")
    ap.add_argument("--max-points", type=int, default=60_000)
    args = ap.parse_args(argv)
    manifest = data.read_manifest(args.dataset)
    env_config = (manifest.get("collect") or manifest.get("imported") or {}).get("env_config") or {}
    env = make(manifest["env"], **{k: v for k, v in env_config.items() if k != "name"})
    plot_point2d_dataset(data.load(args.dataset), env, args.out, max_points=args.max_points)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
