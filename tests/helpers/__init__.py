"""Helpers shared by the tests (no tests here), imported as ``tests.helpers.<module>``:

* ``designators`` -- ``obj()``: an object designator in CRAM notation at a location
  (``on`` and ``name``), for the query tests;
* ``fe_support`` -- build MLNs and databases from text, run the inference
  methods, compare their results (the FastExact tests);
* ``oracle`` -- exact reference inference, independent of FastExact (equation 2.5
  in log space; the FastExact tests);
* ``log_samples`` -- episodes written by hand in the log format and a small
  log_writer episode (the memory_builder tests);
* ``query_episodes`` -- experiences in CRAM notation written as episodes
  (the query tests);
* ``service`` -- a real ``robot-memory serve`` on a free loopback port (the service tests);
* ``real_logs`` -- where the public real robot logs are (``../shared/reallogs``),
  the runs they hold (the real-log tests);
* ``gui_support`` -- synthetic episodes, a memory learned from them, an Xvfb
  server and Tk helpers (the GUI tests and ``tools/gui_screenshot.py``).
"""
