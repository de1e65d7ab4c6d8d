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
    # ray_shooting (Liu's z*) or epsilon (Ferrari-Canny, qhull; slow).
    method: p3
    # Also compute epsilon beside the primary method (a 6-D convex hull per grasp).
    compute_epsilon: false
    # Direction of the cloud's normals: outward (out of the object) or inward.
    normal_direction: outward
    # Torque reference point in the object frame, usually the centre of mass [m].
    torque_origin: [0.0, 0.0, 0.0]
    # Torque scale r [m]; 0 = the largest contact distance from torque_origin.
    object_radius: 0.0
    # --- Query limits: what one query may cost, checked before any evaluation; all
    # read-only (set them here or with -p at start: no process can lift them later).
    # These defaults admit every real grasp and a 1,000,000-point query of 4-contact
    # grasps (p3, 12 cone edges).  The heaviest query they admit takes 1-2 s of the core
    # with any method (2 cores, loaded: p3 1.6 s, p4 1.6-1.9 s, epsilon 0.8 s, exact and
    # ray_shooting 0.2-0.4 s); a 250,000-grasp answer (117 MB) takes seconds more to write
    # and publish.  A node that must answer within a second takes fewer points per message.
    # A stop signal is honoured within one slice of the core (2048 grasps).
    # Most contacts in one message; a larger query gets one ERROR status
    # "cloud has N points (height*width = H*W), more than max_points_per_message = M".
    max_points_per_message: 1000000
    # Most contacts of one grasp; a larger grasp gets an ERROR status
    # "grasp has N contacts, more than max_contacts_per_grasp = 64" (the others are answered).
    max_contacts_per_grasp: 64
    # Most contacts x cone_edges of one grasp, the columns of its linear programs (any
    # method; p4's LP grows fastest): "grasp has N contacts x M cone edges = K wrenches,
    # more than max_lp_columns = 4096".  64 contacts at 64 edges, 16 at 256.
    max_lp_columns: 4096
    # Most contacts x cone_edges of one grasp when epsilon is computed (the points of a
    # 6-D convex hull, whose cost grows steeply): "epsilon: N contacts x M cone edges = K
    # hull points, more than max_hull_points = 128".  10 contacts at 12 edges.
    max_hull_points: 128
    # Largest estimated work of one query: the sum over its grasps of contacts x cone_edges
    # x a method weight (p3 1, p4 n/2, ray_shooting 10, exact 14; epsilon 100 (n x edges)^2
    # per grasp), about 0.1 us each; a costlier query gets one ERROR status
    # "query too costly: estimated work W (...) is more than max_query_work = 12000000".
    max_query_work: 12000000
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
