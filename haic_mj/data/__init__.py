"""The data haic-mj ships: the MuJoCo models and the scenario files.

``models/`` and ``scenarios/`` are top-level folders of the repository; this package
holds them as the symbolic links ``models`` and ``scenarios``, so one lookup —
``importlib.resources.files("haic_mj.data")`` — finds them in a source checkout, an
editable install and a built wheel alike (building the wheel copies the linked files
into it). Code reads them through :data:`haic_mj.MODEL_DIR` and
:data:`haic_mj.SCENARIO_DIR`, never through the repository's path.

No module here: the package exists only to carry the data.
"""
