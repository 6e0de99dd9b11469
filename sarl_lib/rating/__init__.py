"""Human rating sessions: the log, its replay, the rating window.

Thesis 6-1-2.

Modules, lowest first (each imports only the ones above it):

* :mod:`~sarl_lib.rating.records` -- the values of a session file (header, events, scale, errors);
* :mod:`~sarl_lib.rating.protocols` -- the six manual protocols and their learner configs;
* :mod:`~sarl_lib.rating.reader` -- reading and validating a file (never modifies it);
* :mod:`~sarl_lib.rating.log` -- the writable, locked, fsynced session;
* :mod:`~sarl_lib.rating.replay` -- the learner after a session's ratings, and its results;
* :mod:`~sarl_lib.rating.sessions` -- the public face of the five above;
* :mod:`~sarl_lib.rating.plots`, :mod:`~sarl_lib.rating.results` -- the window's figures and the files a
  finished session writes;
* :mod:`~sarl_lib.rating.window`, :mod:`~sarl_lib.rating.launch` -- the widget and the notebook's entry
  points.

Reading sessions (``sessions``) needs neither ipywidgets nor matplotlib.
"""
