"""The paper's simulation studies and the offline tools around the core (``imu-ipp experiment``,
``bench plan``, the estimator demo).

A study's configuration (``config``) names the methods; ``methods`` says what each runs and sets up
what every run shares, ``planners`` builds the greedy, RRT* and waypoint planners through
:mod:`imu_ipp_ros.core.planning.settings`, ``simulate`` flies one Monte Carlo run with the ESKF,
``runner`` runs a study on an executor (``executors``) and streams its records (``study_files``),
``metrics``, ``table`` and ``plots`` summarise it (``diagnostics``: how differently the compared
methods act; ``consistency``: the filter's NEES) and ``cli`` is the command; ``grid`` runs the many
small studies of the ``sensitivity`` map and the ``calibration`` search; ``streams`` seeds every
run's random draws. The arm study (``imu-ipp experiment arm``) has its own configuration
(``arm_config``), cell (``arm_scene``: the UR5, the roadmap, the board's features, the cameras) and
run (``arm_simulate``: planned by the core's arm pipeline, executed by the arm sim's core), and
shares the runner, the metrics, the table and the plots. Modules here may import
:mod:`imu_ipp_ros.core`, NumPy, SciPy, matplotlib
(imported lazily, in ``plots`` and ``estimator_demo``), tqdm and Dask (``runner``, ``executors``),
never ``ros``; the imports run one way (``config`` <- ``methods`` <- ``planners`` <- ``simulate`` <-
``runner`` <- ``cli``; ``config`` <- ``arm_config`` <- ``arm_scene`` <- ``arm_simulate`` <-
``runner``). This ``__init__`` re-exports nothing, so importing one module loads only
what it needs.
"""
