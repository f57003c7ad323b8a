# 2R with unequal links (l1 = 1 m, l2 = 0.5 m): workspace is the annulus 0.5 <= r <= 1.5.
name: planar-2r-unequal
type: planar
links: [1.0, 0.5]
limits: [[-3.141592653589793, 3.141592653589793], [-3.141592653589793, 3.141592653589793]]
