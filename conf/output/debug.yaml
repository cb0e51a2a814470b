# Like default, plus medial/skeleton/sections/joints debug files
dir: null
format: obj
debug: true
html: true
# a bend slider per joint in report.html (o3dcage-bend always has them)
bend: false
bend_joints: 12
