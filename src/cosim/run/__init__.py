"""How it is stepped: the execution, its run configuration, the coupling methods and the compiled engine."""
