"""``python -m models.scenario --reference [PATH]``: the scenario format's reference (docs/scenario.md)."""
from models.scenario.reference import main

raise SystemExit(main())
