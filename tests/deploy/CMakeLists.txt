# Deployment files: docker-compose.yml, Dockerfile, systemd units, DDS profiles.
