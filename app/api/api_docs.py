"""The OpenAPI page at `/docs`: Swagger UI from the package (swagger-ui-dist, vendored from npm), so that
it renders offline; FastAPI's own page and ReDoc load their scripts from a CDN and are off."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse

from app.errors import NotFound

router = APIRouter(include_in_schema=False)

SWAGGER_UI = Path(__file__).resolve().parents[1] / "dashboard" / "vendor" / "swagger-ui"
MEDIA = {"swagger-ui-bundle.js": "text/javascript", "swagger-ui.css": "text/css"}


@router.get("/docs")
def docs(request: Request) -> HTMLResponse:
    """Swagger UI over this service's `/openapi.json` (behind a proxy's root path too)."""
    root = request.scope.get("root_path", "").rstrip("/")
    return get_swagger_ui_html(
        openapi_url=f"{root}{request.app.openapi_url}",
        title=f"{request.app.title} API",
        swagger_js_url=f"{root}/docs/swagger-ui-bundle.js",
        swagger_css_url=f"{root}/docs/swagger-ui.css",
        swagger_favicon_url=f"{root}/dashboard/favicon.svg",
        # the validator badge is an image from the internet
        swagger_ui_parameters={"validatorUrl": None},
    )


@router.get("/docs/{name}")
def asset(name: str) -> FileResponse:
    """Swagger UI's script or style sheet (a fixed set: nothing else on disk can be named)."""
    if name not in MEDIA:
        raise NotFound(f"API docs asset '{name}' does not exist")
    return FileResponse(SWAGGER_UI / name, media_type=MEDIA[name], headers={"Cache-Control": "no-cache"})
