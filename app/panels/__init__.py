"""The panels of one browser. Each builds its widgets, binds them to intents, and renders a
``ClientState``; it imports no session, no services and no other panel."""
