"""Scene data shared by the domain tests."""

#: The scene of DESIGN.md ("Scene JSON"), with the primitive form of ``mesh``.
DESIGN_SCENE = {
    "schema_version": 1,
    "image": {"width": 800, "height": 800, "background": {"color": [0.02, 0.02, 0.03]}},
    "camera": {
        "position": [0, 0, 4],
        "target": [0, 0, 0],
        "up": [0, 1, 0],
        "fov_y_deg": 40,
        "near": 0.1,
        "far": 100,
    },
    "lights": [
        {
            "kind": "directional",
            "direction": [-1, -1, -1],
            "color": [1, 1, 1],
            "intensity": 1.0,
            "shadows": True,
        },
        {"kind": "ambient", "color": [1, 1, 1], "intensity": 0.1},
    ],
    "objects": [
        {
            "name": "ball",
            "mesh": {"primitive": "uv_sphere"},
            "transform": {"translate": [0, 0, 0], "rotate_deg": [0, 0, 0], "scale": 1},
            "material": {
                "base_color": [0.8, 0.8, 0.9],
                "ambient": 1.0,
                "diffuse": 0.8,
                "specular": 0.5,
                "shininess": 32,
                "texture": "diffuse.tga",
                "normal_map": "nm.tga",
                "specular_map": "spec.tga",
            },
        }
    ],
    "shading": {
        "texture_mapping": True,
        "normal_mapping": True,
        "shadows": True,
        "toon": False,
        "xtoon": False,
        "antialiasing": {"samples": 1},
    },
}
