"""Plain numpy forms of the compiled kernels, which the tests check the kernels against:
``collapse`` (edge collapses), ``sat`` (triangle crossings), ``tridist`` (point-triangle distances)."""
