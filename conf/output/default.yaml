# Outputs: cage.<format>, report.json, report.html/md; debug adds stage files
dir: null
format: obj
debug: false
html: true
min_free_mb: 32.0  # refuse an output folder with less free disk space before the run starts
# a bend slider per joint in report.html (o3dcage-bend always has them)
bend: false
bend_joints: 12
