name: cart_pendulum
coordinates: {unactuated: {name: x, velocity: dx}
parameters: {}
