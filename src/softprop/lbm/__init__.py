"""Lattice Boltzmann fluid (lbmpy/pystencils generated D3Q19 kernels) for walled channels."""
