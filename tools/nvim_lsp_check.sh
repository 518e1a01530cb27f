#!/usr/bin/env bash
# Checks `shoal lsp` with a real client: Neovim (Debian's `neovim`
# package, 0.7 or later), headless. Opens a scene with a unit error, waits
# for the server's diagnostics, asks for a hover, prints both.
#
#   apt-get install -y neovim && cargo build --release && tools/nvim_lsp_check.sh
set -euo pipefail
cd "$(dirname "$0")/.."
shoal=${SHOAL:-$PWD/target/release/shoal}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat > "$work/bad.shoal" <<'SCENE'
import std.water
bands 550 nm
sun { zenith = 30 m  irradiance = std.solar.extraterrestrial }
medium m { base = water.sea }
SCENE
cat > "$work/check.lua" <<LUA
local id = vim.lsp.start_client({ name = "shoal", cmd = { "$shoal", "lsp" }, root_dir = "$work" })
vim.lsp.buf_attach_client(0, id)
local ok = vim.wait(20000, function() return #vim.diagnostic.get(0) > 0 end, 100)
if not ok then print("no diagnostics arrived"); vim.cmd("cq") end
for _, d in ipairs(vim.diagnostic.get(0)) do
  local code = d.code or (d.user_data and d.user_data.lsp and d.user_data.lsp.code) or "?"
  print(string.format("diagnostic %d:%d [%s] %s", d.lnum + 1, d.col + 1, code, d.message))
end
local params = { textDocument = { uri = vim.uri_from_bufnr(0) }, position = { line = 2, character = 7 } }
for _, r in pairs(vim.lsp.buf_request_sync(0, "textDocument/hover", params, 10000) or {}) do
  if r.result then print("hover " .. (r.result.contents.value:gsub("\n", " | "))) end
end
vim.cmd("qa!")
LUA
timeout 60 nvim --headless -u NONE "$work/bad.shoal" -c "luafile $work/check.lua" 2>&1
echo
