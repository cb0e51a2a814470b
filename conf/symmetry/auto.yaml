# Detect a global reflection plane and symmetrise the sections
mode: auto
tolerance: 0.02
