# Frictionless spatial grasps (mu = 0): each contact can only push along its
# normal, one primitive wrench per contact, so force closure in R^6 needs at
# least seven contacts.  Object: the cube [-1, 1]^3, outward normals.

friction: 0.0

grasps:
  # Seven contacts, off the face centres so that they can also resist torques:
  # force closure (exact margin N t* = 0.875, epsilon = 0.056).
  - id: seven_on_cube
    expect: {status: ok, force_closure: true}
    contacts:
      - {point: [1.0, 0.0, -0.5], normal: [1, 0, 0]}     # +x face
      - {point: [-1.0, 0.0, 0.5], normal: [-1, 0, 0]}    # -x face
      - {point: [-0.5, 1.0, 0.5], normal: [0, 1, 0]}     # +y face
      - {point: [0.5, 1.0, 0.0], normal: [0, 1, 0]}      # +y face
      - {point: [0.0, -1.0, 0.0], normal: [0, -1, 0]}    # -y face
      - {point: [-0.5, 0.0, 1.0], normal: [0, 0, 1]}     # +z face
      - {point: [0.5, -0.5, -1.0], normal: [0, 0, -1]}   # -z face

  # One contact at the centre of each face: every force passes through the
  # centre, nothing resists a torque, and six wrenches cannot positively span
  # R^6 anyway.  NOT force closure.
  - id: six_face_centres
    expect: {status: ok, force_closure: false}
    contacts:
      - {point: [1, 0, 0], normal: [1, 0, 0]}
      - {point: [-1, 0, 0], normal: [-1, 0, 0]}
      - {point: [0, 1, 0], normal: [0, 1, 0]}
      - {point: [0, -1, 0], normal: [0, -1, 0]}
      - {point: [0, 0, 1], normal: [0, 0, 1]}
      - {point: [0, 0, -1], normal: [0, 0, -1]}

  # Seven contacts are necessary, not sufficient: the six face centres plus one
  # more on the top face still leave torques about two axes unresisted
  # (rank(W) = 4).  NOT force closure.
  - id: seven_mostly_central
    expect: {status: ok, force_closure: false}
    contacts:
      - {point: [1, 0, 0], normal: [1, 0, 0]}
      - {point: [-1, 0, 0], normal: [-1, 0, 0]}
      - {point: [0, 1, 0], normal: [0, 1, 0]}
      - {point: [0, -1, 0], normal: [0, -1, 0]}
      - {point: [0, 0, 1], normal: [0, 0, 1]}
      - {point: [0, 0, -1], normal: [0, 0, -1]}
      - {point: [0.5, 0.5, 1], normal: [0, 0, 1]}
