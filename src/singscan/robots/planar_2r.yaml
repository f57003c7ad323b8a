# The lesson's planar 2R arm: l1 = l2 = 1 m, joints about z, task = xy position.
name: planar-2r
type: planar
links: [1.0, 1.0]
limits: [[-3.141592653589793, 3.141592653589793], [-3.141592653589793, 3.141592653589793]]
