# PUMA 560, standard DH parameters (Corke, "A simple and systematic approach to
# assigning Denavit-Hartenberg parameters", and the Robotics Toolbox model).
# Metres and radians; joint limits from the same model.
name: puma560
type: dh
dh:
  - {a: 0.0,    alpha:  1.5707963267948966, d: 0.0,     theta: 0.0}
  - {a: 0.4318, alpha:  0.0,                d: 0.0,     theta: 0.0}
  - {a: 0.0203, alpha: -1.5707963267948966, d: 0.15005, theta: 0.0}
  - {a: 0.0,    alpha:  1.5707963267948966, d: 0.4318,  theta: 0.0}
  - {a: 0.0,    alpha: -1.5707963267948966, d: 0.0,     theta: 0.0}
  - {a: 0.0,    alpha:  0.0,                d: 0.0,     theta: 0.0}
limits:
  - [-2.792526803190927, 2.792526803190927]   # -160 .. 160 deg
  - [-0.7853981633974483, 3.9269908169744276] # -45 .. 225 deg
  - [-3.9269908169744276, 0.7853981633974483] # -225 .. 45 deg
  - [-1.9198621771937625, 2.9670597283903604] # -110 .. 170 deg
  - [-1.7453292519943295, 1.7453292519943295] # -100 .. 100 deg
  - [-4.642575810304916, 4.642575810304916]   # -266 .. 266 deg
