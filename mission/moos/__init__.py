"""Flying synchron's plans with the real MOOS-IvP middleware.

- :mod:`mission.moos.binaries`: find (or build, with the shared build script)
  the MOOS-IvP binaries;
- :mod:`mission.moos.mission_file`: a complete ``.moos`` mission file (MOOSDB,
  pHelmIvP, pMarinePIDV22, uSimMarineV22, pNodeReporter, pLogger) configured
  from the record's vehicle, for the ``moos-mission`` export format;
- :mod:`mission.moos.client`: a pure-Python client of MOOS's own wire protocol;
- :mod:`mission.moos.alog`: a reader of pLogger's ``.alog`` files;
- :mod:`mission.moos.flight`: fly an exported mission headless under pAntler
  and read back its log;
- :mod:`mission.moos.check`: judge a flown log against the record's plan
  (cross-track, depth, pitch, legs, all-stops);
- :mod:`mission.moos.figure`: draw it (flown track against the plan, depth
  against the planned profile).

``python -m mission.moos RECORD.json`` flies a record's export and prints the
check (see ``docs/moos.md``).
"""
