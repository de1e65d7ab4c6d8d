# The grasp of Fig. 2 of the paper (Bounab, Sidobre, Zaatri; taken from Liu [13]):
# four contacts on an object whose torque origin is the object frame origin.
#
# The paper gives INWARD normals (the friction-cone axes z_i), so this file says
# `normals: inward` and copies its values unchanged.  The same grasp with the
# default outward normals would list each normal negated, e.g. [1, 0, 0] for the
# first contact.
#
# At mu = 0.5 the grasp is force closure (the paper's first test case): every
# method (p3, p4, exact, ray_shooting, epsilon) agrees.  Compare fig2_mu03.yaml.
#
#   grasp-quality evaluate msg_examples/fig2_mu05.yaml --method all

friction: 0.5
cone_edges: 12
normals: inward

grasps:
  - id: fig2
    expect: {status: ok, force_closure: true}
    contacts:
      - {point: [2.0, 0.0, 0.0], normal: [-1, 0, 0]}
      - {point: [0.0, 1.5, 0.0], normal: [0, -1, 0]}
      - {point: [0.0, 0.0, 2.0], normal: [0, 0, -1]}
      - {point: [1.2, -2.0, 0.0], normal: [0, 1, 0]}
