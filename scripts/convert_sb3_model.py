"""Convert a trusted SB3 model and its ``vecnormalize.pkl`` to files that carry no code.

    python scripts/convert_sb3_model.py MODEL.zip [STEM_vecnormalize.pkl] --trust-pickle

writes ``MODEL.zip`` again with no pickled entry in its ``data`` JSON
(:func:`agents.controllers.sb3.write_safe_model`; nothing is unpickled for that) and the
observation statistics of the pickle as ``STEM_vecnormalize.npz``
(:func:`agents.controllers.sb3.convert_vecnormalize`: this step unpickles, so it needs
``--trust-pickle`` and a file you trust).  The shipped policy in ``agents/pretrained`` was
converted with it.
"""

from __future__ import annotations

import argparse
import sys

from agents.controllers.sb3 import convert_vecnormalize, write_safe_model


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", help="SB3 model .zip (rewritten in place)")
    ap.add_argument("pkl", nargs="?", help="its vecnormalize.pkl (converted to .npz beside it)")
    ap.add_argument("--trust-pickle", action="store_true", help="allow unpickling PKL")
    a = ap.parse_args(argv)
    write_safe_model(a.model, a.model)
    if a.pkl:
        out = convert_vecnormalize(
            a.pkl, a.pkl[: -len(".pkl")] + ".npz", trust_pickle=a.trust_pickle
        )
        print(f"wrote {out}")
    print(f"wrote {a.model}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
