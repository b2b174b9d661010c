# A guarded move (like RAPID SearchL): ends on contact, detected by the sensorless force estimate
# scenario: scenarios/contact.toml
# (programs/scenarios/contact.toml pushes back on the tool during the descent).
MoveTo pose(0.40, 0.0, 0.15) with \until force>8N \speed<=0.1 \timeout=10s;
