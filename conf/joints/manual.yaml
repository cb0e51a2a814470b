# User-designated bending nodes: joints.points=[[x,y,z],...] in input coordinates
method: manual
merge_distance: 0.03
