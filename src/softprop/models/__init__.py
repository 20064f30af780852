"""The models: particle types (particles/: geometry, topology, moduli) and their mechanics (mechanics/: the energy terms, each force the exact gradient of its energy unless marked)."""
