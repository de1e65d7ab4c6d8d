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
    # Largest contacts cloud accepted (points); larger ones get an ERROR result.
    max_points_per_message: 1000000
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
