# The probe lattice, bake and runtime sampling library arrive with issues 4 and 5
# (see probes/README.md); nothing is built here yet.
