"""slosh_ocp: multi-tank low-gravity propellant slosh coupled to spacecraft dynamics.

The tank-fixed model (``slosh_ocp.tank``) gives the modal matrices of the m = 0 and m = 1 slosh
families of one cylindrical tank on a flat, paper-approximation or Young–Laplace meniscus
(``slosh_ocp.meniscus``); ``slosh_ocp.config`` reads and validates spacecraft TOML files.
"""

__version__ = "0.1.0"
