"""python -m skfem_granular …: the command line (skfem_granular.app.cli)."""
import sys

from skfem_granular.app.cli import main

sys.exit(main())
