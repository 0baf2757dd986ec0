// SPDX-License-Identifier: GPL-3.0-or-later
// Stand-ins for the globals Flamenco Manager gives a job-type script
// (author, frameChunker, print), and report(), which compiles a job the way
// the Manager does and returns it as JSON. Plain script, no engine's own
// API: tests/flamenco_harness.js loads it under Node.js, tests/flamenco_goja
// under goja, the engine the Manager embeds. Each engine supplies `path`
// itself (Node's path.posix; Go's path package under goja, as the Manager's is).
// frameChunker follows the behaviour Flamenco's own tests pin down: frames
// (N, A-B or A..B, comma-separated) in order, each once, cut into chunks of
// the size given; within a chunk, runs of three or more consecutive frames
// read "A-B", shorter ones are listed ("1-4", "9,10,20,21").
"use strict";

function explode(text) {
    const frames = [];
    const seen = new Set();
    const items = String(text).split(",").map(s => s.trim());
    if (items.length === 1 && items[0] === "") {
        throw "empty range";
    }
    for (const item of items) {
        const m = /^(\d+)\s*(?:(?:-|\.\.)\s*(\d+))?$/.exec(item);
        if (!m) {
            throw `invalid range "${item}"`;
        }
        const a = Number(m[1]), b = m[2] === undefined ? a : Number(m[2]);
        for (let f = a; f <= b; f++) {
            if (!seen.has(f)) {
                seen.add(f);
                frames.push(f);
            }
        }
    }
    return frames;
}

function compress(frames) {
    const parts = [];
    let i = 0;
    while (i < frames.length) {
        let j = i;
        while (j + 1 < frames.length && frames[j + 1] === frames[j] + 1) {
            j++;
        }
        if (j - i >= 2) {
            parts.push(`${frames[i]}-${frames[j]}`);
        } else {
            for (let k = i; k <= j; k++) {
                parts.push(`${frames[k]}`);
            }
        }
        i = j + 1;
    }
    return parts.join(",");
}

function frameChunker(text, size) {
    const frames = explode(text);
    const chunks = [];
    for (let i = 0; i < frames.length; i += size) {
        chunks.push(compress(frames.slice(i, i + size)));
    }
    return chunks;
}

var print = function () {};

var author = {
    Task: (name, type) => ({
        name: name, type: type, commands: [],
        addCommand(c) { this.commands.push(c); },
        addDependency() {},
    }),
    Command: (type, params) => ({ type: type, params: params }),
};

function report(settingsJson) {
    const tasks = [];
    const job = { settings: JSON.parse(settingsJson), addTask: t => tasks.push(t) };
    let error = null;
    try {
        compileJob(job);
    } catch (e) {
        error = String(e);
    }
    return JSON.stringify({
        error: error,
        label: JOB_TYPE.label,
        settings: JOB_TYPE.settings.map(s => s.key),
        tasks: tasks.map(t => ({ name: t.name, type: t.type, commands: t.commands })),
    });
}
