"""The solver core: mesh, compiled kernels, the explicit model (its step as named stages), the plug
points' contracts (protocol), boundary conditions, pore pressure, damping. Imports only fvm.material
(the Material contract)."""
