# No symmetrisation
mode: "off"
