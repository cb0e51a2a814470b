# Outputs: cage.<format>, report.json, report.html/md; debug adds stage files
dir: null
format: obj
debug: false
html: true
