# Parameters of the grasp_quality node, with their defaults.
#   .venv/bin/grasp_quality_node --ros-args --params-file config/grasp_quality.yaml
#   ros2 run grasp_quality grasp_quality_node --ros-args --params-file \
#     $(ros2 pkg prefix grasp_quality)/share/grasp_quality/config/grasp_quality.yaml
grasp_quality:
  ros__parameters:
    # Coulomb friction coefficient (0-10) of contacts whose cloud has no `friction` field.
    friction_coefficient: 0.5
    # Edges of each linearised friction cone (3-256); 12-20 is the paper's advice.
    cone_edges: 12
    # Primary method: p3 (Alg. 1, Q_P3), p4 (Alg. 2, Q_P4), exact (LP margin t*),
    # ray_shooting (Liu's z*) or epsilon (Ferrari-Canny; about 30x the cost of p3).
    method: p3
    # Also compute epsilon beside the primary method (the facet of the 6-D wrench hull
    # nearest the origin, searched from an inner simplex; qhull only where the search
    # cannot certify its answer).
    compute_epsilon: false
    # Direction of the cloud's normals: outward (out of the object) or inward.
    normal_direction: outward
    # Torque reference point in the object frame, usually the centre of mass [m].
    torque_origin: [0.0, 0.0, 0.0]
    # Torque scale r [m]; 0 = the largest contact distance from torque_origin.
    object_radius: 0.0
    # --- Planner measures (off by default), fields of each answer row (NaN when not
    # computed): p_force_closure, p_force_closure_low, p_force_closure_high,
    # expected_margin, min_friction, task_force.  They count in max_query_work: robustness
    # costs uncertainty_samples x (one LP of the method + 0.3 exact LP) a grasp,
    # min_friction about 8 exact LPs, task_force one.
    # Perturbed samples per grasp of p_force_closure (fraction of samples in force closure,
    # with its Wilson 95 % interval) and expected_margin; 0 = off.
    uncertainty_samples: 0
    # Contact uncertainty of the samples: position noise in the tangent plane (object-frame
    # length units), normal tilt (degrees), log-normal friction noise; each >= 0.
    position_sigma: 0.0
    normal_sigma_deg: 0.0
    friction_sigma: 0.0
    # Seed of the samples: the same seed gives the same numbers.
    uncertainty_seed: 0
    # Also compute min_friction, the least common friction at which a grasp is force closure
    # (0: without friction; inf: not even at 10).
    compute_min_friction: false
    # Task wrench [fx, fy, fz, tx, ty, tz] (object frame, torque about torque_origin):
    # task_force is the least total normal force that balances it (inf: none does).  Off
    # (empty) by default; a params file cannot hold an empty list, so it is set only to
    # turn it on, e.g. gravity on 1 kg:
    # task_wrench: [0.0, 0.0, -9.81, 0.0, 0.0, 0.0]
    # --- Query limits: what one query may cost, checked before any evaluation; all
    # read-only (set them here or with -p at start: no process can lift them later).
    # These defaults admit every real grasp and a 1,000,000-point query of 4-contact
    # grasps (p3, 12 cone edges).  A query is worked through in steps of about 0.25 s of
    # estimated work, the node serving its other callbacks (service calls, /diagnostics,
    # parameters) between them.
    # Queries are answered in arrival order: later ones wait behind a large one.  The
    # 1,000,000-point query is answered in about 3.5 s (2 cores), its longest callback
    # about 0.5 s.  A stop signal is honoured between two steps.
    # A refusal is a row of status 2 with the limit's code and, as detail, its value
    # (docs/result-format.md lists the codes and their texts).
    # Most contacts in one message; a larger query is refused in one row, TOO_MANY_POINTS
    # "cloud has more points than max_points_per_message = M".
    max_points_per_message: 1000000
    # Most contacts of one grasp; a larger grasp is refused, TOO_MANY_CONTACTS "grasp has N
    # contacts, more than max_contacts_per_grasp = 64" (the others are answered).
    max_contacts_per_grasp: 64
    # Most contacts x cone_edges of one grasp, the columns of its linear programs (any
    # method; p4's LP grows fastest): TOO_MANY_LP_COLUMNS "grasp has N contacts x M cone
    # edges = K wrenches, more than max_lp_columns = 4096".  64 contacts at 64 edges, 16 at
    # 256.
    max_lp_columns: 4096
    # Most contacts x cone_edges of one grasp when epsilon is computed: the points of the
    # 6-D convex hull qhull builds for a grasp the compiled search cannot certify (up to
    # 0.45 s a grasp at 128 points; the cost grows steeply): TOO_MANY_HULL_POINTS "epsilon:
    # N contacts x M cone edges = K hull points, more than max_hull_points = 128".  10
    # contacts at 12 edges.
    max_hull_points: 128
    # Largest estimated work of one query: the sum over its grasps of contacts x cone_edges
    # x a method weight (p3 1, p4 n/2, exact 2, ray_shooting 3; p3 and p4 also x
    # max(1, n x edges / 2048); epsilon 300 n^1.2 edges^0.5 per grasp), about 0.1 us each, at most 4294967295; a costlier query is refused in one
    # row, QUERY_TOO_COSTLY "query too costly: its estimated work is more than
    # max_query_work = 12000000".
    max_query_work: 12000000
    # Most seconds the reference LPs may take in one query: a grasp the compiled kernels
    # leave undecided (inside the marginal band, an LP at its iteration cap, contacts mixing
    # frictionless and frictional cones) goes to them, at a cost no estimate foresees (a
    # marginal grasp of 64 contacts x 64 edges: seconds an LP).  Each LP gets what is left
    # as HiGHS's time limit; a grasp left after that is answered as an LP that did not
    # finish (not force closure, marginal, e.g. P3_LP_FAILED with scipy status 1).
    max_reference_seconds: 2.0
    # Refuse every parameter change after start ("parameters are locked (lock_parameters
    # was set at start): NAME not changed"). Read-only.
    lock_parameters: false
    # A file holding a shared key (any bytes, e.g. 32 random ones); every answer on
    # ~/result then carries an HMAC-SHA256 of its bytes, which GraspQualityClient checks
    # when given the same file. Empty = off. Read-only.
    auth_key_file: ''
    # Keep-last depth of every topic, reliable and volatile. Read-only: set it at start.
    qos_depth: 10
    # Publish ~/markers (contacts, normals, friction cones) for RViz or Foxglove.
    publish_markers: true
    # Largest number of grasps drawn on ~/markers.
    max_marker_grasps: 50
    # Most grasps given a status of their own on ~/statuses (the text view of each answer,
    # published while something subscribes), the first ones by grasp id. Read-only.
    max_status_grasps: 100
    # Record queries, results, service calls and parameters into this bag directory
    # (rosbag2, MCAP storage); empty = off. An existing path is kept: <path>_1 is used.
    # Read-only: set it at start.
    record_bag: ''
    # Start the next .mcap file of the bag when the current one reaches this size (bytes);
    # 0 = never. Read-only.
    record_split_bytes: 0
    # Chunk compression of the bag: none, zstd or lz4. Read-only.
    record_compression: none
    # Messages waiting for the bag writer at most; more are dropped, counted in
    # /diagnostics and logged. Read-only.
    record_queue_size: 1000
