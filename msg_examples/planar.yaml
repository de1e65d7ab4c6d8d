# Planar grasps: 2-D points and normals, wrench space (fx, fy, tau_z); every
# planar friction cone has two edges (cone_edges does not apply).
# Normals are outward (the default), as a 2-D contour or image pipeline gives them.
#
# The per-grasp `friction:` overrides the file-level one (a --friction flag on the
# command line would override both, and change the expected outcomes below).

friction: 0.5

grasps:
  # Three fingers at 120 degrees on a unit disc.  The normals all pass through the
  # centre, so only friction resists a torque; with mu = 0.5 the grasp is force
  # closure.
  - id: disc_three_fingers
    expect: {status: ok, force_closure: true}
    contacts:
      - {point: [0.0, 1.0], normal: [0.0, 1.0]}
      - {point: [-0.8660254037844386, -0.5], normal: [-0.8660254037844386, -0.5]}
      - {point: [0.8660254037844386, -0.5], normal: [0.8660254037844386, -0.5]}

  # A two-finger pinch on opposite sides of the square [-1, 1]^2, fingers
  # directly opposite each other: force closure for any mu > 0 (Nguyen's
  # antipodal grasp).
  - id: pinch_antipodal
    friction: 0.3
    expect: {status: ok, force_closure: true}
    contacts:
      - {point: [-1.0, 0.0], normal: [-1.0, 0.0]}
      - {point: [1.0, 0.0], normal: [1.0, 0.0]}

  # The same pinch with the fingers offset by 0.5 up and down: the line between
  # them makes atan(1/2) = 26.6 degrees with the normals, outside friction cones
  # of half-angle atan(0.3) = 16.7 degrees.  NOT force closure.
  - id: pinch_offset_mu03
    friction: 0.3
    expect: {status: ok, force_closure: false}
    contacts:
      - {point: [-1.0, 0.5], normal: [-1.0, 0.0]}
      - {point: [1.0, -0.5], normal: [1.0, 0.0]}

  # ... and with mu = 0.6 (half-angle 31 degrees) the line lies inside both
  # cones: force closure.  (At mu = 0.5 exactly the grasp would be marginal.)
  - id: pinch_offset_mu06
    friction: 0.6
    expect: {status: ok, force_closure: true}
    contacts:
      - {point: [-1.0, 0.5], normal: [-1.0, 0.0]}
      - {point: [1.0, -0.5], normal: [1.0, 0.0]}
