// Where a problem is shown: on the parameter field the API named, next to
// the input it concerns, or in the page's banner.

import { ApiError } from "./api.js";

/**
 * Put an error where it belongs: on its parameter field, inline, or in the banner.
 * @param {{page: import("./views/page.js").PageView, params: import("./views/params.js").ParamsView}} views
 * @param {string} vehicle the vehicle whose parameter fields are shown
 * @param {Error} err
 * @param {((msg: string) => void)|null} [inline] shows the message next to the input it concerns
 */
export function placeError({ page, params }, vehicle, err, inline = null) {
  if (!(err instanceof ApiError)) {
    page.showBanner(`Unexpected error: ${err.message}`);
    console.warn(err);
    return;
  }
  let placed = false;
  for (const d of err.details) {
    const loc = d.loc.map(String);
    const i = loc.indexOf("params");
    const field = i >= 0 ? loc[i + 1] : undefined;
    const label = field && params.label(vehicle, field);
    if (field) placed = params.showError(vehicle, field, `${label}: ${d.msg}`) || placed;
  }
  if (!placed && inline) {
    inline(err.message);
    placed = true;
  }
  if (!placed) {
    page.showBanner(err.status >= 500 || err.status === 0 ? `Server problem: ${err.message}` : err.message);
  }
}
