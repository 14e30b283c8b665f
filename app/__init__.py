"""GraspLab's web app (the only package that imports viser) and its command line.

Dependencies point one way, down; ``tests/app/test_structure.py`` checks the import
graph has no cycle. One job per module:

- ``server``: the viser server; on connect it makes a Session, on disconnect closes it.
- ``session``: one controller per browser: its intents, applied in arrival order under
  one lock, each checked by one ``require(permission)``, turned into service calls,
  published as events, rendered into the panels.
- ``panels/``: ``scene``, ``inspection`` (planner, colour, filters, selection),
  ``candidates`` (the glyphs in 3D), ``inspector``, ``labeling`` (labeling, training,
  sharing, sign-in, hotkeys) and ``sim``: each builds its widgets, binds them to intents
  and renders a state; none imports a session, the services or another panel.
- ``services``: no viser; the scene catalogue, planning (cached by bytes), ranking and
  models, the label store, training and the sim pool, shared by every session.
- ``events``: the events between sessions and the hub that carries them (it knows
  sessions only through a protocol).
- ``state``: one ``ClientState`` per browser, the source of truth, with pure functions
  for selection, stepping, next unlabeled and filtering.
- ``intents``: one record per thing a client can ask for.
- ``permissions``: permissions, a client's access, refusals and the labeling tokens.
- ``validate``: client values checked against what each widget offered.
- ``widgets``: binding widgets to intents; setting widgets from state without callbacks.
- ``records``: typed results (``Explanation``, ``TrainReport``) instead of free dicts.
- ``config``: what ``serve`` was started with, and the bounds of client values.
- ``cache``: LRU caches bounded by count or bytes.
- ``markup``: file text escaped for viser's markdown.
- Drawing and view rules: ``scene_view``, ``candidates_view``, ``replay``, ``plots``,
  ``convert`` (viser side); ``view_model``, ``colormap``, ``inspector_text`` (pure).
- ``contributions``: a candidate's score split into its features' (or the heuristic's terms')
  contributions, for the inspector and ``plan --explain``.
- ``cli`` and ``commands/``: the ``grasplab`` command line.
"""
