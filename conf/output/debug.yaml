# Like default, plus medial/skeleton/sections/joints debug files
dir: null
format: obj
debug: true
html: true
