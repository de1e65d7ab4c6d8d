# Degenerate spatial grasps: all contact points on one line.  A force applied at a
# point of that line has no moment about the line, so no combination of contact
# forces can resist a torque about it, whatever the friction: rank(W) = 5 < 6 and
# the grasp is NOT force closure (P4 reports "contacts collinear").
# Outward normals.  High friction on purpose, to show it does not help.

friction: 1.0

grasps:
  # A two-finger pinch on opposite faces of the cube [-1, 1]^3 (two points are
  # always collinear): the object can spin about the line between the fingers.
  - id: pinch
    expect: {status: ok, force_closure: false}
    contacts:
      - {point: [-1, 0, 0], normal: [-1, 0, 0]}
      - {point: [1, 0, 0], normal: [1, 0, 0]}

  # A U-shaped bracket (prongs at -2 <= x <= -1 and 1 <= x <= 2) held by four
  # fingers on the outer and inner faces of both prongs, all on the x axis.
  - id: u_bracket_four_collinear
    friction: 0.5
    expect: {status: ok, force_closure: false}
    contacts:
      - {point: [-2, 0, 0], normal: [-1, 0, 0]}   # outer face of the left prong
      - {point: [-1, 0, 0], normal: [1, 0, 0]}    # inner face of the left prong
      - {point: [1, 0, 0], normal: [-1, 0, 0]}    # inner face of the right prong
      - {point: [2, 0, 0], normal: [1, 0, 0]}     # outer face of the right prong
