"""slamnav: EKF-SLAM, potential-field navigation and dynamic-programming return home.

Layers (a module imports only from its own layer or below; see tests/test_layers.py):

0 ``errors``, ``types``, ``geometry``, ``config``
1 ``models``, ``world``
2 ``slam``, ``planning``
3 ``simulation``, ``datasets``, ``io``, ``metrics``
4 ``mission``
5 ``experiments``, ``viz``, ``report``
6 ``cli``
"""

__version__ = "0.1.0"
