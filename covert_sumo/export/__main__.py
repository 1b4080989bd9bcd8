"""``python -m covert_sumo.export RUN_DIR``: the export command on its own."""

from covert_sumo.export.cli import main

raise SystemExit(main())
