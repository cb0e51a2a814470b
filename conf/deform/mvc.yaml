# Mean value coordinates (o3dcage/deform/mvc.py): exact for affine maps of the cage, defined everywhere
method: mvc
