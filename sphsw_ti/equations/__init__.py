"""The shallow-water equations: exact solutions and discrete moving steady states."""
