// SPDX-License-Identifier: GPL-3.0-or-later
// Runs a Flamenco job-type script under Node.js, as Flamenco Manager's
// JavaScript engine would, with stand-ins for the globals it provides
// (author, path, frameChunker, print), and prints the compiled job as JSON:
//   node flamenco_harness.js JOB_TYPE.js SETTINGS_JSON
// frameChunker follows the behaviour Flamenco's own tests pin down: frames
// (N, A-B or A..B, comma-separated) in order, each once, cut into chunks of
// the size given; within a chunk, runs of three or more consecutive frames
// read "A-B", shorter ones are listed ("1-4", "9,10,20,21").
"use strict";
const fs = require("fs");
const vm = require("vm");
const posix = require("path").posix;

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

const [script, settingsJson] = process.argv.slice(2);
const context = vm.createContext({
    print: () => {},
    frameChunker: frameChunker,
    path: {
        join: posix.join, dirname: posix.dirname, basename: posix.basename,
        stem: p => posix.parse(p).name,
    },
    author: {
        Task: (name, type) => ({
            name: name, type: type, commands: [],
            addCommand(c) { this.commands.push(c); },
            addDependency() {},
        }),
        Command: (type, params) => ({ type: type, params: params }),
    },
});
vm.runInContext(fs.readFileSync(script, "utf8"), context, { filename: script });
const tasks = [];
const job = { settings: JSON.parse(settingsJson), addTask: t => tasks.push(t) };
let error = null;
try {
    vm.runInContext("compileJob", context)(job);
} catch (e) {
    error = String(e);
}
const jobType = vm.runInContext("JOB_TYPE", context);
console.log(JSON.stringify({
    error: error,
    label: jobType.label,
    settings: jobType.settings.map(s => s.key),
    tasks: tasks.map(t => ({ name: t.name, type: t.type, commands: t.commands })),
}));
