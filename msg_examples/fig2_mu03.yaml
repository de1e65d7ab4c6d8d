# The grasp of Fig. 2 of the paper again (same contacts as fig2_mu05.yaml, inward
# normals as the paper gives them), now with mu = 0.3: the friction cones are too
# narrow and the grasp is NOT force closure.  Every method agrees; Q_P3 and Q_P4
# are infinite (null in --json), the exact margin t* is negative and the
# ray-shooting z* is above 1.
#
#   grasp-quality evaluate msg_examples/fig2_mu03.yaml --method all

friction: 0.3
cone_edges: 12
normals: inward

grasps:
  - id: fig2
    expect: {status: ok, force_closure: false}
    contacts:
      - {point: [2.0, 0.0, 0.0], normal: [-1, 0, 0]}
      - {point: [0.0, 1.5, 0.0], normal: [0, -1, 0]}
      - {point: [0.0, 0.0, 2.0], normal: [0, 0, -1]}
      - {point: [1.2, -2.0, 0.0], normal: [0, 1, 0]}
