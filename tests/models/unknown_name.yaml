name: cart_pendulum
coordinates:
  unactuated: {name: x, velocity: dx}
  actuated: {name: theta, velocity: dtheta}
parameters: {m: 0.23, M: 2.5, l: 0.36, g: 9.81}
definitions:
  Xi: 4/3*(M + m) - m*cos(theta)**2
dynamics:
  M11: -m*g*cos(thetaa)*sin(theta)/Xi
  M12: 4/(3*Xi)
  M21: (M + m)*g*sin(theta)/(l*Xi)
  M22: -cos(theta)/(l*Xi)
input: {transformed: U, physical: u, u: U}
design:
  case: II
  gains: {kappa1: 1, kappa2: 1, kappa3: 1, kappa4: 1, kappa5: 1}
