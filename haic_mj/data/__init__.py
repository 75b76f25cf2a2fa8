"""The data haic-mj ships: the MuJoCo models, the scenario files, the starter scenario.

``models/`` and ``scenarios/`` are top-level folders of the repository; this package
holds them as the symbolic links ``models`` and ``scenarios``, so one lookup —
``importlib.resources.files("haic_mj.data")`` — finds them in a source checkout, an
editable install and a built wheel alike (building the wheel copies the linked files
into it). ``starter.yaml`` is the commented scenario ``haic-mj init`` writes. Code reads
them through :data:`haic_mj.MODEL_DIR` and
:data:`haic_mj.SCENARIO_DIR`, never through the repository's path.

No module lives here and this file imports nothing: the package exists only to carry
the data, and nothing should import it (read the folders through their paths).
"""
