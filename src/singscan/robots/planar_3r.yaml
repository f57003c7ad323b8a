# Planar 3R positioning the tip in the xy plane: redundant (3 joints, 2 task rows).
name: planar-3r
type: planar
links: [1.0, 0.8, 0.5]
limits: [[-3.141592653589793, 3.141592653589793], [-3.141592653589793, 3.141592653589793], [-3.141592653589793, 3.141592653589793]]
