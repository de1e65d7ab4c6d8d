# Invalid input inside a well-formed file.  The file itself is fine, so
# `grasp-quality evaluate` reads it and exits 0; the bad grasps are reported with
# status "invalid" and a message saying what is wrong, and the good grasp in the
# same file is still evaluated.  (A malformed file -- bad YAML, a missing `point`,
# a misspelt key -- is different: nothing is evaluated and the exit status is 2.)

friction: 0.5
normals: inward

grasps:
  # A zero normal has no direction: an input error, never a silent zero.
  - id: zero_normal
    expect: {status: invalid, error_contains: zero}
    contacts:
      - {point: [2.0, 0.0, 0.0], normal: [0, 0, 0]}
      - {point: [0.0, 1.5, 0.0], normal: [0, -1, 0]}
      - {point: [0.0, 0.0, 2.0], normal: [0, 0, -1]}
      - {point: [1.2, -2.0, 0.0], normal: [0, 1, 0]}

  # NaN (YAML `.nan`, JSON `NaN`) in a coordinate, e.g. from a failed
  # perception step.
  - id: nan_point
    expect: {status: invalid, error_contains: NaN}
    contacts:
      - {point: [2.0, 0.0, 0.0], normal: [-1, 0, 0]}
      - {point: [0.0, .nan, 0.0], normal: [0, -1, 0]}
      - {point: [0.0, 0.0, 2.0], normal: [0, 0, -1]}
      - {point: [1.2, -2.0, 0.0], normal: [0, 1, 0]}

  # Negative friction is rejected too.
  - id: negative_friction
    friction: -0.1
    expect: {status: invalid, error_contains: friction}
    contacts:
      - {point: [2.0, 0.0, 0.0], normal: [-1, 0, 0]}
      - {point: [0.0, 1.5, 0.0], normal: [0, -1, 0]}
      - {point: [0.0, 0.0, 2.0], normal: [0, 0, -1]}
      - {point: [1.2, -2.0, 0.0], normal: [0, 1, 0]}

  # The Fig. 2 grasp, valid: evaluated as usual despite its invalid neighbours.
  - id: fig2_valid
    expect: {status: ok, force_closure: true}
    contacts:
      - {point: [2.0, 0.0, 0.0], normal: [-1, 0, 0]}
      - {point: [0.0, 1.5, 0.0], normal: [0, -1, 0]}
      - {point: [0.0, 0.0, 2.0], normal: [0, 0, -1]}
      - {point: [1.2, -2.0, 0.0], normal: [0, 1, 0]}
