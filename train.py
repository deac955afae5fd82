"""Train an agent on a TransBoat task; see ``python train.py --help`` and :mod:`agents.train`."""

from agents.train import main

if __name__ == "__main__":
    raise SystemExit(main())
