"""The engine's file readers and writers that take arrays and names, never a Rig: weight files
(:mod:`.weightfiles`: npz, JSON, Maya XML) and glTF skins (:mod:`.gltf`)."""
